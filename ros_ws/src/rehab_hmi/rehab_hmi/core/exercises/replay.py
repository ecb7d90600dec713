"""Direct therapy (akdogan2011 section 5.6): the stored teaching replayed by
PID, ``repetitions`` times; the taught force limit stops it and re-initialises.

Phases: ``to_start`` (PID to the taught start at the active assistive
``assist_speed_deg_s``) -> ``path_settle_s`` (rules ``session``) after it,
``replay`` (PID along the taught motion) -> done after the repetitions.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from rehab_hmi.core.exercise_plan import ModeSpec
from rehab_hmi.core.exercises.base import Exercise, Phase, Reference, tracking_error
from rehab_hmi.core.exercises.taught import TaughtMotion


class TaughtExercise(Exercise):
    """An exercise that follows a stored teaching (the session's ``taught``)."""

    needs_teaching = True

    @property
    def taught(self) -> TaughtMotion:
        """The stored teaching (the session refuses these exercises without one)."""
        taught = self.setup.taught
        if taught is None:
            raise ValueError(f"{self.name} needs a stored teaching")
        return taught

    def reinit_target(self) -> float:
        return self.taught.start

    def repetition_sample(self, tt: float) -> tuple[float, float] | None:
        """(q, q̇) of the taught motion `tt` after the first repetition began (the repetition
        counted); None, and the exercise done, after the last."""
        session, taught, reps = self.session, self.taught, self.spec.repetitions
        period = taught.period
        k = int(tt // period) if period > 0 else reps
        if k >= reps:
            session.set_reps(reps)
            session.finish("completed")
            return None
        session.set_reps(k)
        return taught.sample(tt - k * period)


class ReplayExercise(TaughtExercise):
    name = "replay"

    def start(self, t: float, qj: float) -> ModeSpec:
        session, setup = self.session, self.setup
        self.path = setup.path_to(t, qj, self.taught.start, speed=setup.assist_speed)
        self.replay_t0 = 0.0
        session.enter(Phase.TO_START, t)
        return self.spec.pid_mode(Phase.TO_START.value)

    def step(self, t: float, qj: float, vj: float, push: float) -> tuple[Reference, ModeSpec | None]:
        session, setup = self.session, self.setup
        if session.phase == Phase.TO_START:
            qd, vd, ad = self.path.sample(t)
            if t >= self.path.t_end + float(setup.thresholds["path_settle_s"]):
                session.enter(Phase.REPLAY, t)
                self.replay_t0 = t
            return setup.ref(qd, vd, ad), None
        sample = self.repetition_sample(t - self.replay_t0)
        return (setup.ref(self.taught.end) if sample is None else setup.ref(*sample)), None

    def metrics(self, a: dict[str, np.ndarray], q_deg: np.ndarray) -> dict[str, Any]:
        return tracking_error(a, (Phase.REPLAY,))
