"""Passive exercise (akdogan2011 section 5.1): PID position control along an
LSPB start -> far end -> start, ``repetitions`` times, at the therapist's
speed; the reference never leaves the ROM.

Phases: ``moving`` -> done ``settle_s`` (rules) after the path has ended.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from rehab_hmi.core.exercise_plan import ModeSpec
from rehab_hmi.core.exercises.base import SAME_ANGLE_RAD, Exercise, Phase, Reference, tracking_error


class PassiveExercise(Exercise):
    name = "passive"

    def start(self, t: float, qj: float) -> ModeSpec:
        s = self.spec
        # from where the limb is to the start first, unless it is there already
        self.approach = abs(qj - s.rom[0]) > SAME_ANGLE_RAD
        lead = [qj, s.rom[0]] if self.approach else [s.rom[0]]
        self.path = self.setup.path_through(t, lead + [s.rom[1], s.rom[0]] * s.repetitions)
        self.session.enter(Phase.MOVING, t)
        return s.pid_mode(Phase.MOVING.value)

    def step(self, t: float, qj: float, vj: float, push: float) -> tuple[Reference, ModeSpec | None]:
        s, session = self.spec, self.session
        qd, vd, ad = self.path.sample(t)
        seg = self.path.segment_index(t)
        session.set_reps(min(s.repetitions, max(0, (seg - 1) // 2 if self.approach else seg // 2)))
        if t >= self.path.t_end + float(self.ex["settle_s"]):
            session.set_reps(s.repetitions)
            session.finish("completed")
        return self.setup.ref(qd, vd, ad), None

    def metrics(self, a: dict[str, np.ndarray], q_deg: np.ndarray) -> dict[str, Any]:
        return tracking_error(a, (Phase.MOVING,))
