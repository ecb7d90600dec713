"""The graph's code tables: the integer constants of ``rehab_msgs`` and their
names, in one place (no rclpy).

Every package that writes or reads a method, a safety state, a PSTIL level
or an interaction mode uses these; ``tests/core/test_codes.py`` checks that
they equal the message definitions' constants.
"""
from __future__ import annotations

from enum import IntEnum


class Method(IntEnum):
    """rehab_msgs/Reference METHOD_* (pan2013 Fig. 8: 0 LSPB, 1 linear, 2 pulse linear)."""

    LSPB = 0
    LINEAR = 1
    PULSE_LINEAR = 2
    CUBIC = 3
    QUINTIC = 4
    ANALYTIC = 5    # closed-form trajectory (the zhang2011 circle through IK)
    HOLD = 6        # no plan: hold the last position


class SafetyState(IntEnum):
    """rehab_msgs/SafetyStatus STATE_*."""

    OK = 0
    SAFE_HOLD = 1   # gravity-compensated stiff hold at the fault position
    ESTOP = 2       # brakes engaged, motor torque off, latched
    STOPPED = 3     # stopped by the HMI's supervisor
    FINISHED = 4    # session finished normally


class PstilLevel(IntEnum):
    """rehab_msgs/PstilState LEVEL_* (pan2013: no, small, large disturbance)."""

    NONE = 0
    SMALL = 1
    LARGE = 2


class InteractionMode(IntEnum):
    """rehab_msgs/InteractionState MODE_* (zhang2011 eq. 7: assistance or resistance)."""

    NONE = 0
    ASSIST = 1
    RESIST = 2


def _names(enum: type[IntEnum]) -> dict[int, str]:
    return {int(m): m.name.lower() for m in enum}


#: code -> name, e.g. METHOD_NAMES[2] == "pulse_linear"
METHOD_NAMES: dict[int, str] = _names(Method)
#: name -> code
METHOD_CODES: dict[str, int] = {name: code for code, name in METHOD_NAMES.items()}
#: the interpolation methods a plan may name (the others are stream states)
INTERPOLATION_METHODS: tuple[str, ...] = ("lspb", "linear", "pulse_linear", "cubic", "quintic")
SAFETY_STATES: dict[int, str] = _names(SafetyState)
PSTIL_LEVELS: dict[int, str] = _names(PstilLevel)
INTERACTION_MODES: dict[int, str] = _names(InteractionMode)
