"""The roles a node can have in a composed process's loop
(:mod:`rehab_contracts.loop_manager`), in the order of a period; plain names
(no rclpy), so that a node set file's roles are checked against the same
table."""
from __future__ import annotations

HARDWARE, INTERPOLATOR, EVALUATOR, CONTROLLER, RECORDER = "hardware", "interpolator", "evaluator", "controller", \
    "recorder"
#: the loop's roles in the order of a period: the hardware reads, the others update in this order, the
#: hardware writes (the recorder observes, it takes no part)
ROLES = (HARDWARE, INTERPOLATOR, EVALUATOR, CONTROLLER)
#: the roles updated between the hardware's read and its write, in order
UPDATED = ROLES[1:]
#: every role a node can declare
ALL_ROLES = (*ROLES, RECORDER)
