"""The phases of the HMI's exercises (akdogan2011 section 5) and the
reference an exercise step gives.

The phase names are those of the recorded data (the session log, the mode
switches, the ``/rehab/plan`` id): a phase is a ``str`` enum whose value is
that name.
"""
from __future__ import annotations

from enum import Enum

import numpy as np

Reference = tuple[np.ndarray, np.ndarray, np.ndarray]   # (q, q̇, q̈) of every joint [rad, rad/s, rad/s^2]


class Phase(str, Enum):
    """The phases of every exercise; the value is the name in the recorded data."""

    IDLE = "idle"
    MOVING = "moving"            # passive
    FREE = "free"                # active, isotonic, isokinetic
    HOLDING = "holding"          # isokinetic: at the set speed
    TEACHING = "teaching"        # teach
    IMPEDANCE = "impedance"      # active assistive
    ASSIST = "assist"            # active assistive (PID), reactive (impedance toward the taught motion)
    RETURN = "return"            # active assistive, reactive: PID back to the start
    APPROACH = "approach"        # isometric
    SETTLE = "settle"
    LOAD = "load"
    RELEASE = "release"
    TO_START = "to_start"        # replay
    REPLAY = "replay"
    DRIVE = "drive"              # reactive: PID to the taught limit
    STOPPING = "stopping"        # any exercise after a supervisor stop
    REINIT = "reinit"
    STOPPED = "stopped"
    DONE = "done"

    __str__ = str.__str__        # the name, in messages and f-strings
    __format__ = str.__format__


STOP_PHASES = (Phase.STOPPING, Phase.REINIT, Phase.STOPPED)
