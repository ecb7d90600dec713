"""What an exercise sees of the session that runs it: the one-way interface
between :mod:`rehab_hmi.core.exercise_session` and the exercises.

An exercise gets two things when the session builds it
(``EXERCISES[name](setup, session)``):

- :class:`ExerciseSetup`: what is fixed for the whole exercise (the plan,
  this exercise's rules, the rules' ``session`` thresholds, the step, a
  stored teaching) and the pure helpers built on it (a reference from the
  exercise joint's angle, an LSPB path);
- :class:`SessionControl`: the five things of the running session it may
  read (start time, phase and when it was entered, repetitions done,
  finished) and the five actions it may take (enter a phase, switch the
  controller mode, count repetitions, add a log line, finish).

Nothing else of the session (its supervisor, stops, log, results) is
reachable from an exercise, and no exercise module imports the session.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from rehab_contracts.motion_profile import Path
from rehab_hmi.core.exercise_plan import ExerciseSpec, ModeSpec
from rehab_hmi.core.exercises.phases import Phase, Reference
from rehab_hmi.core.exercises.taught import TaughtMotion
from rehab_hmi.core.rules import DEG


@dataclass(frozen=True)
class ExerciseSetup:
    """The fixed inputs of one exercise and the pure helpers on them."""

    spec: ExerciseSpec
    dt: float                              # the step [s]
    rules: dict[str, Any]                  # this exercise's rules (``exercises.<name>``)
    thresholds: dict[str, Any]             # the rules' ``session`` table
    hold: np.ndarray                       # the held pose: every joint's start [rad]
    assist_speed: float                    # active assistive's ``assist_speed_deg_s`` [rad/s]
    taught: TaughtMotion | None = None     # replay, reactive: the stored teaching

    @classmethod
    def of(cls, spec: ExerciseSpec, dt: float, taught: TaughtMotion | None = None) -> ExerciseSetup:
        """The setup of `spec`'s exercise; the speed of the position paths that complete or undo a
        motion is active assistive's ``assist_speed_deg_s`` (rules) for every exercise."""
        rules = spec.rules
        return cls(spec, dt, rules.exercise(spec.exercise), rules.data["session"],
                   np.array(spec.start_pose(), dtype=float),
                   float(rules.exercise("active_assistive")["assist_speed_deg_s"]) * DEG, taught)

    def ref(self, qj: float, vj: float = 0.0, aj: float = 0.0) -> Reference:
        """The reference of every joint: the exercise joint at (qj, vj, aj), the others held."""
        q = self.hold.copy()
        v = np.zeros_like(q)
        a = np.zeros_like(q)
        j = self.spec.j
        q[j], v[j], a[j] = qj, vj, aj
        return q, v, a

    def path_through(self, t: float, points: list[float], speed: float | None = None) -> Path:
        """An LSPB from time t through `points` at `speed` (default: the exercise's), blended at the
        rules' ``session.path_accel_deg_s2``."""
        return Path(points, speed or self.spec.speed, float(self.thresholds["path_accel_deg_s2"]) * DEG, 0.0, t0=t)

    def path_to(self, t: float, q_from: float, q_to: float, speed: float | None = None,
                via: list[float] | None = None) -> Path:
        """An LSPB from time t, q_from -> q_to (then through `via`)."""
        return self.path_through(t, [q_from, q_to] + (via or []), speed)


class SessionControl(Protocol):
    """The running session as an exercise may see and change it."""

    @property
    def t0(self) -> float:
        """When the exercise started [s]."""

    @property
    def phase(self) -> Phase:
        """The current phase."""

    @property
    def phase_t(self) -> float:
        """When the current phase was entered [s]."""

    @property
    def reps(self) -> int:
        """Repetitions done."""

    @property
    def finished(self) -> bool:
        """The exercise has ended (completed, timed out or stopped)."""

    def enter(self, phase: Phase, t: float) -> None:
        """Enter `phase` at time t (logged)."""

    def set_mode(self, mode: ModeSpec, t: float) -> ModeSpec:
        """Switch the controller to `mode` at time t (recorded); gives `mode` back."""

    def set_reps(self, n: int) -> None:
        """Set the repetitions done."""

    def note(self, text: str) -> None:
        """Add a line to the session's event log."""

    def finish(self, outcome: str, reason: str = "") -> None:
        """End the exercise with `outcome` (completed, timeout) and a reason."""
