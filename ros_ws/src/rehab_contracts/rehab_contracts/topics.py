"""Topic and service names of the graph: the one table every node, tool and
test uses (no rclpy)."""
from __future__ import annotations

# Topics
JOINT_STATES = "/joint_states"
COMMAND = "/rehab/command"
REFERENCE = "/rehab/reference"
PSTIL = "/rehab/pstil"
MODE = "/rehab/mode"
PLAN = "/rehab/plan"
SAFETY = "/rehab/safety"
INTERACTION = "/rehab/interaction"
PATIENT_EFFORT = "/rehab/patient/effort"
WRENCH_PREFIX = "/rehab/wrench/"
DIAGNOSTICS = "/diagnostics"
ROBOT_DESCRIPTION = "/robot_description"
CLOCK = "/clock"
TF = "/tf"
TF_STATIC = "/tf_static"

# Services
ESTOP_SERVICE = "/rehab/emergency_stop"
RESET_SERVICE = "/rehab/reset"
TARE_SERVICE = "/rehab/tare"
CLAIM_SERVICE = "/rehab/claim_command"
