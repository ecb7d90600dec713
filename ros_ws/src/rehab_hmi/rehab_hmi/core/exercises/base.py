"""What every exercise of the HMI's state machine is (akdogan2011 section 5):
its phases, a start (the first controller mode and phase) and a step (the
reference of the next step, and a new mode when the phase changes).

The session (rehab_hmi.core.exercise_session) does what all exercises share:
the safety supervisor, the stops, the log and the results; an exercise only
moves through its own phases (:mod:`.phases`), and sees of the session only
its :class:`~.context.ExerciseSetup` and :class:`~.context.SessionControl`.
"""
from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from rehab_hmi.core.exercise_plan import ModeSpec
from rehab_hmi.core.exercises.context import ExerciseSetup, SessionControl
from rehab_hmi.core.exercises.phases import Phase, Reference

__all__ = ["SAME_ANGLE_RAD", "AnchoredExercise", "Exercise", "Phase", "Reference", "tracking_error"]

# "Equal" for the limb's angle: within round-off of a measured angle (not a rule: a numerical tolerance)
SAME_ANGLE_RAD = 1e-3


class Exercise:
    """One exercise's phases. Subclasses set ``name`` (the rules' exercise) and
    implement :meth:`start` and :meth:`step`; :meth:`metrics` adds their own results."""

    name: ClassVar[str] = ""
    needs_teaching: ClassVar[bool] = False

    def __init__(self, setup: ExerciseSetup, session: SessionControl) -> None:
        self.setup = setup
        self.session = session
        self.spec = setup.spec
        self.ex = setup.rules                    # this exercise's rules (rules ``exercises.<name>``)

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

    def __init__(self, setup: ExerciseSetup, session: SessionControl) -> None:
        super().__init__(setup, session)
        self.anchor: tuple[float, float] = (0.0, 0.0)

    def start_anchor(self, qj: float) -> None:
        self.anchor = (qj, 0.0)

    def anchor_ref(self, qj: float) -> Reference:
        tau_a = float(self.ex["anchor_tau_s"])
        qa, _ = self.anchor
        va = (qj - qa) / tau_a
        qa = qa + self.setup.dt * va
        self.anchor = (qa, va)
        return self.setup.ref(qa, va, 0.0)


def tracking_error(a: dict[str, np.ndarray], phases: tuple[Phase, ...]) -> dict[str, Any]:
    """The largest |q - qd| [deg] while in `phases` (none when never there)."""
    moving = np.isin(a["phase"], [p.value for p in phases])
    if not moving.any():
        return {}
    return {"max_tracking_error_deg": float(np.max(np.abs(np.degrees(a["q"] - a["qd"])[moving])))}
