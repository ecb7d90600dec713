"""Topic and service names of the graph: the one table every node, tool and
test uses (no rclpy), with the names of the force sensors whose wrenches are
published under :data:`WRENCH_PREFIX`."""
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
WRENCH_PREFIX = "/rehab/wrench/"          # + a sensor name: geometry_msgs/WrenchStamped
DIAGNOSTICS = "/diagnostics"
ROBOT_DESCRIPTION = "/robot_description"
CLOCK = "/clock"
RESULTS = "/rehab/hmi/results"            # std_msgs/String: each exercise's results (JSON) when it ends
TF = "/tf"
TF_STATIC = "/tf_static"

#: message type of a wrench topic (``WRENCH_PREFIX + sensor``)
WRENCH_TYPE = "geometry_msgs/msg/WrenchStamped"
#: message type of each topic above
TYPES: dict[str, str] = {
    JOINT_STATES: "sensor_msgs/msg/JointState",
    COMMAND: "rehab_msgs/msg/EffortCommand",
    REFERENCE: "rehab_msgs/msg/Reference",
    PSTIL: "rehab_msgs/msg/PstilState",
    MODE: "rehab_msgs/msg/ControlMode",
    PLAN: "rehab_msgs/msg/ExercisePlan",
    SAFETY: "rehab_msgs/msg/SafetyStatus",
    INTERACTION: "rehab_msgs/msg/InteractionState",
    PATIENT_EFFORT: "sensor_msgs/msg/JointState",
    DIAGNOSTICS: "diagnostic_msgs/msg/DiagnosticArray",
    ROBOT_DESCRIPTION: "std_msgs/msg/String",
    CLOCK: "rosgraph_msgs/msg/Clock",
    RESULTS: "std_msgs/msg/String",
    TF: "tf2_msgs/msg/TFMessage",
    TF_STATIC: "tf2_msgs/msg/TFMessage",
}

#: the force sensor at the pedal: the controller's default wrench topic is ``WRENCH_PREFIX + PEDAL_SENSOR``
PEDAL_SENSOR = "pedal"
PEDAL_WRENCH = WRENCH_PREFIX + PEDAL_SENSOR
#: the topics of a session (what the recorder records by default, and a
#: synthetic session bag holds), with their types; another wrench topic is
#: found in the graph
SESSION_TOPICS: dict[str, str] = {
    **{t: TYPES[t] for t in (JOINT_STATES, COMMAND, REFERENCE)},
    PEDAL_WRENCH: WRENCH_TYPE,
    **{t: TYPES[t] for t in (PATIENT_EFFORT, INTERACTION, PSTIL, MODE, PLAN, SAFETY, DIAGNOSTICS,
                             ROBOT_DESCRIPTION, CLOCK, TF, TF_STATIC)},
}
#: the session topics published once and kept for late joiners (LATCHED_QOS)
LATCHED: frozenset[str] = frozenset({MODE, PLAN, ROBOT_DESCRIPTION, TF_STATIC})

# Services
ESTOP_SERVICE = "/rehab/emergency_stop"
RESET_SERVICE = "/rehab/reset"
TARE_SERVICE = "/rehab/tare"
CLAIM_SERVICE = "/rehab/claim_command"

# The HMI's services
START_SERVICE = "/rehab/hmi/start_exercise"
HMI_ESTOP_SERVICE = "/rehab/hmi/emergency_stop"
HMI_RESET_SERVICE = "/rehab/hmi/reset"
HMI_PAUSE_SERVICE = "/rehab/hmi/pause"     # category 2: controlled stop, held
HMI_STOP_SERVICE = "/rehab/hmi/stop"       # category 1: controlled stop, then brakes and torque off

#: the force/torque sensors of a limb, thigh first (akdogan2011: one on the
#: thigh, one on the calf); each publishes on ``WRENCH_PREFIX + name``
FORCE_SENSORS: tuple[str, str] = ("thigh", "calf")

