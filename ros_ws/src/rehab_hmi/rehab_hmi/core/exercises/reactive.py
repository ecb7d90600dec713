"""Reactive therapy (akdogan2011 section 5.6: the robot "assists the patient to
complete the motion"): an impedance pulls the limb along the taught motion
(stiffness ``assist_stiffness_nm_rad``); when the patient resists (a force
against the taught motion above ``resist_force_n``, after the first
``resist_after_s``), PID drives the limb to the taught limit in that direction
and back (rules ``exercises.reactive``).

Phases: ``assist`` -> ``drive`` (PID to the taught limit) -> ``return`` (PID
back to the taught start) -> done ``path_settle_s`` (rules ``session``) after
it; ``assist`` alone is done after the repetitions.
"""
from __future__ import annotations

import math

from rehab_hmi.core.exercise_plan import ModeSpec
from rehab_hmi.core.exercises.base import Phase, Reference
from rehab_hmi.core.exercises.replay import TaughtExercise

# The taught motion counts as moving (it has a direction to resist) above this speed: a numerical
# tolerance on the taught motion's central difference, not a rule
MOVING_RAD_S = 1e-3


class ReactiveExercise(TaughtExercise):
    name = "reactive"

    def start(self, t: float, qj: float) -> ModeSpec:
        self.path = None
        mode = self.spec.impedance_mode(Phase.ASSIST.value, stiffness_override=float(self.ex["assist_stiffness_nm_rad"]))
        self.session.enter(Phase.ASSIST, t)
        return mode

    def step(self, t: float, qj: float, vj: float, push: float) -> tuple[Reference, ModeSpec | None]:
        if self.session.phase == Phase.ASSIST:
            return self.assist_step(t, qj, push)
        return self.drive_step(t)

    def resists(self, tt: float, vd: float, push: float) -> bool:
        return (tt > float(self.ex["resist_after_s"]) and abs(vd) > MOVING_RAD_S
                and math.copysign(1.0, vd) * push < -float(self.ex["resist_force_n"]))

    def assist_step(self, t: float, qj: float, push: float) -> tuple[Reference, ModeSpec | None]:
        session, setup, taught = self.session, self.setup, self.taught
        tt = t - session.t0
        sample = self.repetition_sample(tt)
        if sample is None:
            return setup.ref(taught.end), None
        qd, vd = sample
        if not self.resists(tt, vd, push):
            return setup.ref(qd, vd), None
        lim = taught.limits[1] if vd > 0 else taught.limits[0]
        session.note(f"{t:.3f} s: patient resists ({push:.1f} N): drive to the taught limit "
                              f"{math.degrees(lim):.1f} deg")
        self.path = setup.path_to(t, qj, lim, speed=setup.assist_speed, via=[taught.start])
        session.enter(Phase.DRIVE, t)
        mode = session.set_mode(self.spec.pid_mode(Phase.DRIVE.value, gains_from=self.name), t)
        return setup.ref(*self.path.sample(t)), mode

    def drive_step(self, t: float) -> tuple[Reference, ModeSpec | None]:
        session, setup = self.session, self.setup
        qd, vd, ad = self.path.sample(t)
        if session.phase == Phase.DRIVE and self.path.segment_index(t) >= 1:
            session.enter(Phase.RETURN, t)
        if t >= self.path.t_end + float(setup.thresholds["path_settle_s"]):
            session.set_reps(session.reps + 1)
            session.finish("completed")
        return setup.ref(qd, vd, ad), None
