"""What every exercise of the HMI's state machine is (akdogan2011 section 5):
its phases, a start (the first controller mode and phase) and a step (the
reference of the next step, and a new mode when the phase changes).

The session (:class:`rehab_hmi.core.exercise_session.ExerciseSession`) does
what all exercises share: the safety supervisor, the stops, the log and the
results; an exercise only moves through its own phases. The phase names are
those of the recorded data (the session log, the mode switches, the
``/rehab/plan`` id): a phase is a ``str`` enum whose value is that name.
"""
from __future__ import annotations

from enum import Enum
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from rehab_hmi.core.exercise_plan import ModeSpec

if TYPE_CHECKING:
    from rehab_hmi.core.exercise_session import ExerciseSession

Reference = tuple[np.ndarray, np.ndarray, np.ndarray]   # (q, q̇, q̈) of every joint [rad, rad/s, rad/s^2]

# "Equal" for the limb's angle: within round-off of a measured angle (not a rule: a numerical tolerance)
SAME_ANGLE_RAD = 1e-3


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


class Exercise:
    """One exercise's phases. Subclasses set ``name`` (the rules' exercise) and
    implement :meth:`start` and :meth:`step`; :meth:`metrics` adds their own results."""

    name: ClassVar[str] = ""
    needs_teaching: ClassVar[bool] = False

    def __init__(self, session: ExerciseSession) -> None:
        self.session = session
        self.spec = session.spec
        self.ex = session.ex                     # this exercise's rules (rules ``exercises.<name>``)

    def start(self, t: float, qj: float) -> ModeSpec:
        """Enter the first phase at time t, the joint at qj; the first controller mode."""
        raise NotImplementedError

    def step(self, t: float, qj: float, vj: float, push: float) -> tuple[Reference, ModeSpec | None]:
        """One step of a running exercise: the reference and a new mode (None: unchanged)."""
        raise NotImplementedError

    def reinit_target(self) -> float:
        """Where a force-limit stop re-initialises the limb (akdogan2011 section 5.6): the exercise's start."""
        return self.spec.rom[0]

    def metrics(self, a: dict[str, np.ndarray], q_deg: np.ndarray) -> dict[str, Any]:
        """This exercise's own results from the session log `a` (angles `q_deg` in degrees)."""
        return {}


class AnchoredExercise(Exercise):
    """An impedance exercise whose equilibrium trails the limb with the time
    constant ``anchor_tau_s`` (rules; the paper's Kd gives tens of newtons only
    over a degree or so, so the equilibrium moves with the limb)."""

    def __init__(self, session: ExerciseSession) -> None:
        super().__init__(session)
        self.anchor: tuple[float, float] = (0.0, 0.0)

    def start_anchor(self, qj: float) -> None:
        self.anchor = (qj, 0.0)

    def anchor_ref(self, qj: float) -> Reference:
        tau_a = float(self.ex["anchor_tau_s"])
        qa, _ = self.anchor
        va = (qj - qa) / tau_a
        qa = qa + self.session.dt * va
        self.anchor = (qa, va)
        return self.session.ref(qa, va, 0.0)


def tracking_error(a: dict[str, np.ndarray], phases: tuple[Phase, ...]) -> dict[str, Any]:
    """The largest |q - qd| [deg] while in `phases` (none when never there)."""
    moving = np.isin(a["phase"], [p.value for p in phases])
    if not moving.any():
        return {}
    return {"max_tracking_error_deg": float(np.max(np.abs(np.degrees(a["q"] - a["qd"])[moving])))}
