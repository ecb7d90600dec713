"""The exercises where the patient moves alone against the robot's impedance
(akdogan2011 sections 5.2-5.4): active (transparent: the smallest impedance
that does not vibrate), isotonic (the resistance level's impedance, section
5.3 rules) and isokinetic (transparent until the limb reaches the set speed,
then the law resists above it, section 5.4).

Phases: ``free`` (limb_impedance, the equilibrium trailing the limb) until
the repetitions are done (a repetition: the far end reached, then the
start) or the therapist's duration has passed (a timeout). Isokinetic adds
``holding`` while the limb is at the set speed: entered at
``hold_enter_speed_ratio`` of it, left below ``hold_leave_speed_ratio`` (rules).
"""
from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from rehab_hmi.core.exercise_plan import ModeSpec
from rehab_hmi.core.exercises.base import AnchoredExercise, Phase, Reference
from rehab_hmi.core.exercises.context import ExerciseSetup, SessionControl
from rehab_hmi.core.rules import DEG


class FreeExercise(AnchoredExercise):
    """The limb moves freely against the impedance; repetitions are counted."""

    first_phase: ClassVar[Phase] = Phase.FREE
    exercise_phases: ClassVar[tuple[Phase, ...]] = (Phase.FREE, Phase.HOLDING, Phase.TEACHING)

    def __init__(self, setup: ExerciseSetup, session: SessionControl) -> None:
        super().__init__(setup, session)
        self.at_end = False

    def mode(self) -> ModeSpec:
        return self.spec.impedance_mode(self.first_phase.value)

    def start(self, t: float, qj: float) -> ModeSpec:
        mode = self.mode()
        self.start_anchor(qj)
        self.session.enter(self.first_phase, t)
        return mode

    def count_reps(self, qj: float) -> None:
        """A repetition: within ``rep_band_deg`` (rules) of the far end, then of the start."""
        session = self.session
        band = float(self.setup.thresholds["rep_band_deg"]) * DEG
        a, b = self.spec.rom
        d = self.spec.direction
        if not self.at_end and (qj - b) * d >= -band:
            self.at_end = True
        elif self.at_end and (qj - a) * d <= band:
            self.at_end = False
            session.set_reps(session.reps + 1)
            session.note(f"repetition {session.reps}")

    def check_end(self, t: float) -> None:
        session, s = self.session, self.spec
        limit = s.request.duration_s
        if session.reps >= s.repetitions:
            session.finish("completed")
        elif limit and t - session.t0 >= limit:
            session.finish("timeout", f"{session.reps} of {s.repetitions} repetitions in {limit:g} s")

    def step(self, t: float, qj: float, vj: float, push: float) -> tuple[Reference, ModeSpec | None]:
        self.count_reps(qj)
        self.check_speed(t, vj)
        self.check_end(t)
        return self.anchor_ref(qj), None

    def check_speed(self, t: float, vj: float) -> None:
        """Isokinetic only: the holding phase."""

    def metrics(self, a: dict[str, np.ndarray], q_deg: np.ndarray) -> dict[str, Any]:
        """The peak force at the sensor per direction of motion: faster than
        ``moving_speed_fraction`` (rules) of the set speed, either way."""
        s = self.spec
        frac = float(self.setup.thresholds["moving_speed_fraction"])
        v = a["v"]
        ex_phase = np.isin(a["phase"], [p.value for p in self.exercise_phases])
        fl = (v > frac * s.speed) & ex_phase
        ext = (v < -frac * s.speed) & ex_phase
        return {"peak_force_positive_motion_n": float(np.max(np.abs(a["f"][fl]))) if fl.any() else None,
                "peak_force_negative_motion_n": float(np.max(np.abs(a["f"][ext]))) if ext.any() else None}


class ActiveExercise(FreeExercise):
    name = "active"


class IsotonicExercise(FreeExercise):
    name = "isotonic"

    def mode(self) -> ModeSpec:
        return self.spec.impedance_mode(self.first_phase.value, level_impedance=True)


class IsokineticExercise(FreeExercise):
    name = "isokinetic"

    def mode(self) -> ModeSpec:
        return self.spec.impedance_mode(self.first_phase.value, iso=True)

    def check_speed(self, t: float, vj: float) -> None:
        session, speed = self.session, self.spec.speed
        holding = abs(vj) >= float(self.ex["hold_enter_speed_ratio"]) * speed
        if holding and session.phase == Phase.FREE:
            session.enter(Phase.HOLDING, t)
        elif not holding and session.phase == Phase.HOLDING and abs(vj) < float(self.ex["hold_leave_speed_ratio"]) * speed:
            session.enter(Phase.FREE, t)

    def metrics(self, a: dict[str, np.ndarray], q_deg: np.ndarray) -> dict[str, Any]:
        out = super().metrics(a, q_deg)
        hold = a["phase"] == Phase.HOLDING.value
        if hold.any():
            sp = np.degrees(np.abs(a["v"][hold]))
            out.update(holding_speed_min_deg_s=float(sp.min()), holding_speed_max_deg_s=float(sp.max()),
                       holding_speed_p5_deg_s=float(np.percentile(sp, 5)),
                       holding_speed_p95_deg_s=float(np.percentile(sp, 95)),
                       holding_s=float(hold.sum() * self.setup.dt))
        return out
