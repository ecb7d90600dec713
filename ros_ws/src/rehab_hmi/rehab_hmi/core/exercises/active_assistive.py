"""Active assistive exercise (akdogan2011 section 5.5): impedance while the
patient moves; when the patient's push (the sensed force with the limb's
carried weight removed) has exceeded ``assist_after_force_n`` after a move of
``assist_after_move_deg`` and then drops below zero short of the end, PID
completes the ROM and brings the limb back (rules ``exercises.active_assistive``).

Phases: ``impedance`` -> ``assist`` (PID to the far end; also when the end is
reached within ``end_reached_deg``) -> ``return`` (PID back to the start) ->
``path_settle_s`` (rules ``session``) later the next repetition's
``impedance``, or done.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from rehab_hmi.core.exercise_plan import ModeSpec
from rehab_hmi.core.exercises.base import AnchoredExercise, Phase, Reference
from rehab_hmi.core.exercises.context import ExerciseSetup, SessionControl
from rehab_hmi.core.rules import DEG


class ActiveAssistiveExercise(AnchoredExercise):
    name = "active_assistive"

    def __init__(self, setup: ExerciseSetup, session: SessionControl) -> None:
        super().__init__(setup, session)
        self.push_f: float | None = None         # the (optionally low-passed) push the drop is judged on
        self.pushed = False
        self.switch_point: dict[str, Any] | None = None
        self.path = None

    def start(self, t: float, qj: float) -> ModeSpec:
        mode = self.spec.impedance_mode(Phase.IMPEDANCE.value)
        self.start_anchor(qj)
        self.session.enter(Phase.IMPEDANCE, t)
        return mode

    def filtered(self, push: float) -> float:
        tf = float(self.ex.get("force_filter_s", 0.0))
        dt = self.setup.dt
        self.push_f = push if self.push_f is None or tf <= 0 else self.push_f + dt / (tf + dt) * (push - self.push_f)
        return self.push_f

    def step(self, t: float, qj: float, vj: float, push: float) -> tuple[Reference, ModeSpec | None]:
        push = self.filtered(push)
        if self.session.phase == Phase.IMPEDANCE:
            return self.impedance_step(t, qj, push)
        return self.position_step(t, qj)

    def impedance_step(self, t: float, qj: float, push: float) -> tuple[Reference, ModeSpec | None]:
        s, session, setup = self.spec, self.session, self.setup
        a, b = s.rom
        d = s.direction
        moved = (qj - a) * d >= float(self.ex["assist_after_move_deg"]) * DEG
        if moved and push * d >= float(self.ex["assist_after_force_n"]):
            self.pushed = True
        reached = (qj - b) * d >= -float(self.ex["end_reached_deg"]) * DEG
        if not (reached or (self.pushed and push * d < 0.0)):
            return self.anchor_ref(qj), None
        session.note(f"{t:.3f} s: patient force {push:.2f} N at {math.degrees(qj):.1f} deg: "
                              + ("end reached" if reached else "dropped below zero: position control"))
        self.switch_point = {"t": t, "q_deg": math.degrees(qj), "push_n": push, "reached": reached}
        self.path = setup.path_to(t, qj, b, speed=setup.assist_speed, via=[a])
        session.enter(Phase.ASSIST, t)
        mode = session.set_mode(s.pid_mode(Phase.ASSIST.value, gains_from=self.name), t)
        self.pushed = False
        return setup.ref(*self.path.sample(t)), mode

    def position_step(self, t: float, qj: float) -> tuple[Reference, ModeSpec | None]:
        s, session, setup = self.spec, self.session, self.setup
        qd, vd, ad = self.path.sample(t)
        if session.phase == Phase.ASSIST and self.path.segment_index(t) >= 1:
            session.enter(Phase.RETURN, t)
        if t < self.path.t_end + float(setup.thresholds["path_settle_s"]):
            return setup.ref(qd, vd, ad), None
        session.set_reps(session.reps + 1)
        session.note(f"repetition {session.reps}")
        if session.reps >= s.repetitions:
            session.finish("completed")
            return setup.ref(qd, vd, ad), None
        self.start_anchor(qj)
        session.enter(Phase.IMPEDANCE, t)
        mode = session.set_mode(s.impedance_mode(Phase.IMPEDANCE.value), t)
        return self.anchor_ref(qj), mode

    def metrics(self, a: dict[str, np.ndarray], q_deg: np.ndarray) -> dict[str, Any]:
        return {"switch": self.switch_point} if self.switch_point is not None else {}
