"""Robototherapy teaching (akdogan2011 section 5.6): the therapist moves the
patient's limb with the robot at its lowest impedance; the position and force
histories and their maxima are recorded (the session's ``teaching_record``).

Phases: ``teaching`` -> done after the therapist's duration, or (no duration)
after the therapist's repetitions.
"""
from __future__ import annotations

from rehab_hmi.core.exercises.base import Phase
from rehab_hmi.core.exercises.free import FreeExercise


class TeachExercise(FreeExercise):
    name = "teach"
    first_phase = Phase.TEACHING

    def check_end(self, t: float) -> None:
        session, s = self.session, self.spec
        limit = s.request.duration_s
        if (limit and t - session.t0 >= limit) or (not limit and session.reps >= s.repetitions):
            session.finish("completed")
