"""Isometric exercise (akdogan2011 section 5.2, eqs. 15-16): the set load at
the ROM's far end (the paper's extension limit), F_g = m g sin(θ2),
τ = F_g l_calf.

Phases (rules ``exercises.isometric``): ``approach`` (transparent, the ROM
wall) -> ``settle`` when the limb is within ``at_limit_deg`` of the far end
and slower than ``still_deg_s`` (back to ``approach`` if it leaves) -> ``load``
after ``load_delay_s`` -> ``release`` after ``hold_s`` -> after ``release_s``
the next repetition's ``approach``, or done. A duration set by the therapist
ends it as a timeout.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from rehab_hmi.core.exercise_plan import ModeSpec
from rehab_hmi.core.exercises.base import AnchoredExercise, Phase, Reference
from rehab_hmi.core.rules import DEG


class IsometricExercise(AnchoredExercise):
    name = "isometric"

    def start(self, t: float, qj: float) -> ModeSpec:
        mode = self.spec.impedance_mode(Phase.APPROACH.value)
        self.start_anchor(qj)
        self.session.enter(Phase.APPROACH, t)
        return mode

    def at_limit(self, qj: float, vj: float) -> bool:
        b = self.spec.rom[1]
        return abs(qj - b) <= float(self.ex["at_limit_deg"]) * DEG and abs(vj) <= float(self.ex["still_deg_s"]) * DEG

    def next_phase(self, t: float, qj: float, vj: float) -> ModeSpec | None:
        session, s, phase = self.session, self.spec, self.session.phase
        waited = t - session.phase_t
        if phase == Phase.APPROACH and self.at_limit(qj, vj):
            session.enter(Phase.SETTLE, t)
        elif phase == Phase.SETTLE:
            if not self.at_limit(qj, vj):
                session.enter(Phase.APPROACH, t)
            elif waited >= float(self.ex["load_delay_s"]):
                session.enter(Phase.LOAD, t)
                return session.set_mode(s.impedance_mode(Phase.LOAD.value, load=True), t)
        elif phase == Phase.LOAD and waited >= float(self.ex["hold_s"]):
            session.enter(Phase.RELEASE, t)
            session.set_reps(session.reps + 1)
            return session.set_mode(s.impedance_mode(Phase.RELEASE.value), t)
        elif phase == Phase.RELEASE and waited >= float(self.ex["release_s"]):
            if session.reps >= s.repetitions:
                session.finish("completed")
            else:
                session.enter(Phase.APPROACH, t)
        return None

    def step(self, t: float, qj: float, vj: float, push: float) -> tuple[Reference, ModeSpec | None]:
        session = self.session
        mode = self.next_phase(t, qj, vj)
        limit = self.spec.request.duration_s
        if limit and t - session.t0 >= limit and not session.finished:
            session.finish("timeout", f"phase {session.phase.value} after {limit:g} s")
        return self.anchor_ref(qj), mode

    def metrics(self, a: dict[str, np.ndarray], q_deg: np.ndarray) -> dict[str, Any]:
        load = a["phase"] == Phase.LOAD.value
        if not load.any():
            return {}
        f = np.abs(a["f"][load])
        tail = f[len(f) // 2:]
        return {"load_force_n": self.spec.load_force_n, "mean_force_n": float(tail.mean()),
                "angle_change_deg": float(np.ptp(q_deg[load]))}
