"""One exercise, step by step: the HMI's mode state machine (akdogan2011
section 5), without ROS.

Each exercise is one class of :mod:`rehab_hmi.core.exercises` (the registry
``EXERCISES``, by the rules' exercise name) that moves through its own phases
(:class:`~rehab_hmi.core.exercises.base.Phase`); the session around it does
what they share: the supervisor, the stops, the log and the results. An
exercise sees of it only its ExerciseSetup and the session as a
SessionControl (:mod:`rehab_hmi.core.exercises.context`). The
thresholds are rules (``session``, ``exercises.<name>``, ``safety``,
``robototherapy`` in rules/akdogan2011.yaml).

Every step it takes the joint state and the two force sensors, checks the
safety supervisor, advances the exercise's phase, and returns the reference
for the next step, a new controller mode when the phase changes, and
whether the plant must engage its emergency stop. The hmi node and the
in-process runner (rehab_tools.exercise_sim) call the same code.

Phases (entry -> exit):

- passive: ``moving`` (PID along an LSPB start -> end -> start, repetitions
  times, at the set speed; the reference never leaves the ROM) -> done
  ``settle_s`` after the path has ended.
- active / isotonic / isokinetic: ``free`` (limb_impedance; the impedance's
  equilibrium trails the limb by ``anchor_tau_s``) until the repetitions are
  done (a repetition: the far end reached, then the start). Isokinetic adds
  ``holding`` while the speed is at the set value (the law resists above it).
- active_assistive: ``impedance`` -> ``assist`` when the patient's push
  (sensed force with the limb's carried weight removed) has exceeded
  ``assist_after_force_n`` and then drops below zero short of the end (PID
  completes the ROM) -> ``return`` (PID back to the start) -> next repetition.
- isometric: ``approach`` (transparent, ROM wall) -> ``settle`` when the
  limb is at the far end and still -> ``load`` after ``load_delay_s`` (the
  robot applies τ = F_g l_calf) -> ``release`` after ``hold_s`` -> done.
- teach: ``teaching`` (lowest impedance, the therapist moves the limb; the
  position and force histories and their maxima are recorded) -> done after
  the duration.
- replay: ``to_start`` (PID to the taught start) -> ``replay`` (PID along the
  taught motion) -> done after the repetitions.
- reactive: ``assist`` (impedance pulling toward the taught motion) ->
  ``drive`` when the patient resists (PID to the taught limit) -> ``return``.
- any phase -> ``stopping`` on a supervisor stop (category 0: at once;
  1, 2: controlled, the reference at rest within ``safety.stop_ramp_s``, then
  ``safety.stop_settle_s``) -> ``reinit`` (force limits: PID back to the
  start, then ``safety.reinit_settle_s``) -> ``stopped`` (latched until the
  therapist resets; the session ends).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rehab_contracts.limb_split import split_model
from rehab_contracts.motion_profile import Path
from rehab_contracts.robot_model import RobotModel
from rehab_contracts.topics import FORCE_SENSORS
from rehab_hmi.core.exercise_plan import ExerciseSpec, ModeSpec
from rehab_hmi.core.exercises import EXERCISES
from rehab_hmi.core.exercises.context import ExerciseSetup
from rehab_hmi.core.exercises.phases import STOP_PHASES, Phase, Reference
from rehab_hmi.core.exercises.taught import TaughtMotion
from rehab_hmi.core.rules import JOINTS
from rehab_hmi.core.supervisor import Limits, Stop, Supervisor, controlled_stop_reference

# the URDF frame of each force sensor (rehab_contracts.topics.FORCE_SENSORS): "<sensor>_sensor"
SENSOR_FRAMES = {s: f"{s}_sensor" for s in FORCE_SENSORS}


@dataclass
class StepOut:
    reference: Reference
    mode: ModeSpec | None = None
    estop: str | None = None
    finished: bool = False
    events: list[str] = field(default_factory=list)


class ExerciseSession:
    def __init__(self, spec: ExerciseSpec, model: RobotModel, dt: float = 0.001,
                 teaching: dict | None = None, taught_max_force_n: float | None = None) -> None:
        if list(model.joint_names) != list(JOINTS):
            raise ValueError(f"the HMI drives Physiotherobot's joints {JOINTS}, the model has {model.joint_names}")
        if spec.exercise not in EXERCISES:
            raise ValueError(f"unknown exercise {spec.exercise}")
        self.spec, self.model, self.dt = spec, model, dt
        self.rules = spec.rules
        self.j = spec.j
        self.robot, self.limb, self.has_limb = split_model(model)
        safety = self.rules.data["safety"]
        cats = {e: self.rules.stop_category(e) for e in safety["events"]}
        self.supervisor = Supervisor(Limits(spec.force_limit_n, spec.speed_limit, spec.rom, spec.rom_margin), cats)
        self.ramp_s = float(safety["stop_ramp_s"])
        self.phase = Phase.IDLE
        self.mode: ModeSpec | None = None
        self.limb_gravity = 0.0
        self.t0 = 0.0
        self.stop_state: dict[str, Any] = {}
        self.reps = 0
        self.phase_t = 0.0
        self.finished = False
        self.outcome = "running"
        self.reason = ""
        self.log: dict[str, list] = {k: [] for k in ("t", "q", "v", "qd", "f", "push", "phase")}
        self.switches: list[dict] = []
        self.events: list[str] = []
        self.teaching = teaching
        self.last_ref = None
        self.taught: TaughtMotion | None = None
        self.taught_force_limit: float | None = None
        kind = EXERCISES[spec.exercise]
        if kind.needs_teaching:
            if not teaching:
                raise ValueError(f"{spec.exercise} needs a stored teaching")
            self.taught = TaughtMotion.from_teaching(teaching, spec, taught_max_force_n)
            self.taught_force_limit = self.taught.force_limit_n
        self.setup = ExerciseSetup.of(spec, dt, self.taught)
        self.hold = self.setup.hold
        self.exercise = kind(self.setup, self)   # the exercise sees the setup and SessionControl only

    # ------------------------------------------------------------------ helpers
    def interaction_torque(self, q: np.ndarray, forces: dict[str, np.ndarray]) -> np.ndarray:
        tau = np.zeros(len(JOINTS))
        for name, frame in SENSOR_FRAMES.items():
            f = forces.get(name)
            if f is not None:
                tau += self.model.frame_jacobian(q, frame)[:3].T @ np.asarray(f, dtype=float)
        return tau

    def set_mode(self, mode: ModeSpec, t: float) -> ModeSpec:
        self.mode = mode
        self.limb_gravity = float(mode.params.get("li_limb_gravity", 1.0 if mode.law == "pid_gravity" else 0.0))
        self.switches.append({"t": t, "phase": mode.phase, "law": mode.law})
        return mode

    def enter(self, phase: Phase, t: float) -> None:
        self.phase, self.phase_t = phase, t
        self.events.append(f"{t:.3f} s: {phase.value}")

    def set_reps(self, n: int) -> None:
        """SessionControl: the repetitions done."""
        self.reps = n

    def note(self, text: str) -> None:
        """SessionControl: a line of the event log."""
        self.events.append(text)

    def finish(self, outcome: str, reason: str = "") -> None:
        if not self.finished:
            self.finished, self.outcome, self.reason = True, outcome, reason
            if self.phase != Phase.STOPPED:
                self.phase = Phase.DONE
            self.events.append(f"finished: {outcome}{' (' + reason + ')' if reason else ''}")

    # ------------------------------------------------------------------ start
    def start(self, t: float, q: np.ndarray) -> StepOut:
        """The first mode and reference; refuses (ValueError) when the supervisor does."""
        reason = self.supervisor.may_start()
        if reason:
            raise ValueError(reason)
        self.t0 = t
        qj = float(q[self.j])
        self.supervisor.start_from(qj)
        mode = self.set_mode(self.exercise.start(t, qj), t)
        return StepOut(self.setup.ref(qj), mode=mode, events=list(self.events))

    # ------------------------------------------------------------------ step
    def step(self, t: float, q: np.ndarray, v: np.ndarray, forces: dict[str, np.ndarray],
             plant_fault: str | None = None) -> StepOut:
        s = self.spec
        q = np.asarray(q, dtype=float)
        v = np.asarray(v, dtype=float)
        qj, vj = float(q[self.j]), float(v[self.j])
        tau = self.interaction_torque(q, forces)
        f = tau[self.j] / s.radius_m
        g_l = self.limb.gravity(q)[self.j] if self.has_limb else 0.0
        push = (tau[self.j] + self.limb_gravity * g_l) / s.radius_m
        out_mode: ModeSpec | None = None
        estop = None
        n_events = len(self.events)
        # supervisor
        if not self.finished:
            # the limits apply to the patient's (and the therapist's) net force: the sensed force less the
            # limb weight the robot carries in this mode (all of it under position control)
            stop = self.supervisor.check(t, qj, vj, push, self.taught_force_limit, plant_fault)
            if stop is not None:
                out_mode, estop = self.on_stop(stop, t, qj, vj)
        ref = None
        if self.phase in STOP_PHASES:
            ref, m2, e2 = self.stop_step(t, qj, push)
            out_mode = m2 or out_mode
            estop = e2 or estop
        elif not self.finished:
            ref, m2 = self.exercise.step(t, qj, vj, push)
            out_mode = m2 or out_mode
        if ref is None:   # finished: hold the last reference
            ref = self.last_ref if self.last_ref is not None else self.setup.ref(qj)
        self.last_ref = ref
        self.record(t, qj, vj, float(ref[0][self.j]), f, push)
        return StepOut(ref, mode=out_mode, estop=estop, finished=self.finished, events=self.events[n_events:])

    def record(self, t: float, qj: float, vj: float, qd: float, f: float, push: float) -> None:
        for key, value in (("t", t), ("q", qj), ("v", vj), ("qd", qd), ("f", f), ("push", push),
                           ("phase", self.phase.value)):
            self.log[key].append(value)

    # ------------------------------------------------------------------ stops
    def on_stop(self, stop: Stop, t: float, qj: float, vj: float):
        self.events.append(f"{t:.3f} s: STOP category {stop.category} ({stop.event}): {stop.reason}")
        mode = None
        estop = None
        self.stop_state = {"t": t, "q": qj, "v": vj, "stop": stop}
        if stop.category == 0:
            estop = f"{stop.event}: {stop.reason}"
            self.enter(Phase.STOPPED, t)
            self.finish("stopped", f"category 0 ({stop.event}): {stop.reason}")
        else:
            self.enter(Phase.STOPPING, t)
            mode = self.set_mode(self.spec.pid_mode(Phase.STOPPING.value, gains_from="passive"), t)
        return mode, estop

    def stop_step(self, t: float, qj: float, push: float = 0.0):
        st = self.stop_state
        if self.phase == Phase.STOPPING:
            return self.stopping_step(t)
        if self.phase == Phase.REINIT:
            return self.reinit_step(t, qj, push)
        return self.setup.ref(st.get("hold", st["q"])), None, None

    def stopping_step(self, t: float):
        """The controlled stop (categories 1, 2); then brakes (1), a re-initialisation (force limits) or held."""
        st = self.stop_state
        stop: Stop = st["stop"]
        estop = None
        tt = t - st["t"]
        qd, vd, ad = controlled_stop_reference(st["q"], st["v"], self.ramp_s, tt)
        if tt >= self.ramp_s + float(self.rules.data["safety"]["stop_settle_s"]):
            if stop.category == 1:
                estop = f"category 1 stop after the controlled stop ({stop.event}): {stop.reason}"
                self.enter(Phase.STOPPED, t)
                self.finish("stopped", f"category 1 ({stop.event}): {stop.reason}")
            elif stop.event in ("force_limit", "taught_force_limit"):
                start = self.exercise.reinit_target()
                st["path"] = self.setup.path_to(t, qd, start, speed=self.setup.assist_speed)
                st["hold"] = start
                self.enter(Phase.REINIT, t)
            else:
                st["hold"] = qd
                self.enter(Phase.STOPPED, t)
                self.finish("stopped", f"category 2 ({stop.event}): {stop.reason}")
        return self.setup.ref(qd, vd, ad), None, estop

    def reinit_step(self, t: float, qj: float, push: float):
        """Back to the exercise's start under PID, unless the patient still pushes above the device's limit."""
        st = self.stop_state
        stop: Stop = st["stop"]
        limit = self.spec.force_limit_n    # the device's limit (the taught one stopped the therapy)
        if abs(push) > limit:
            # the patient still pushes too hard: do not drive against them, hold where the limb is
            st["hold"] = qj
            self.events.append(f"{t:.3f} s: re-initialisation aborted, force {abs(push):.1f} N above "
                               f"{limit:.1f} N: held at {math.degrees(qj):.1f} deg")
            self.enter(Phase.STOPPED, t)
            self.finish("stopped", f"category 2 ({stop.event}): {stop.reason}; re-initialisation aborted at "
                        f"{math.degrees(qj):.1f} deg (force {abs(push):.1f} N)")
            return self.setup.ref(qj), None, None
        path: Path = st["path"]
        qd, vd, ad = path.sample(t)
        if t >= path.t_end + float(self.rules.data["safety"]["reinit_settle_s"]):
            self.enter(Phase.STOPPED, t)
            self.finish("stopped", f"category 2 ({stop.event}): {stop.reason}; position re-initialised")
        return self.setup.ref(qd, vd, ad), None, None

    def emergency_stop(self, t: float, requester: str, reason: str) -> StepOut:
        stop = self.supervisor.emergency_button(t, requester, reason)
        qj = self.log["q"][-1] if self.log["q"] else float(self.hold[self.j])
        mode, estop = self.on_stop(stop, t, qj, 0.0) if stop else (None, None)
        return StepOut(self.setup.ref(qj), mode=mode, estop=estop, finished=self.finished)

    def therapist_stop(self, t: float, event: str, category: int, reason: str) -> StepOut | None:
        """The therapist's pause (category 2: controlled stop, held) or stop (category 1: controlled stop,
        then brakes and torque off); None when a stop is latched already."""
        stop = self.supervisor.trigger(t, event, reason, category=category)
        if stop is None:
            return None
        qj = self.log["q"][-1] if self.log["q"] else float(self.hold[self.j])
        vj = self.log["v"][-1] if self.log["v"] else 0.0
        mode, estop = self.on_stop(stop, t, qj, vj)
        return StepOut(self.setup.ref(qj), mode=mode, estop=estop, finished=self.finished)

    # ------------------------------------------------------------------ results
    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.asarray(v) for k, v in self.log.items()}

    def results(self) -> dict[str, Any]:
        a = self.arrays()
        s = self.spec
        if a["t"].size == 0:
            return {"repetitions": 0, "metrics": {}}
        q = np.degrees(a["q"])
        metrics: dict[str, Any] = {"phases": self.switches, "outcome": self.outcome}
        lo, hi = sorted(math.degrees(x) for x in s.rom)
        metrics["beyond_rom_deg"] = float(max(0.0, q.max() - hi, lo - q.min()))
        metrics.update(self.exercise.metrics(a, q))
        return {"rom_min_deg": float(q.min()), "rom_max_deg": float(q.max()),
                "peak_force_n": float(np.max(np.abs(a["f"]))), "peak_net_force_n": float(np.max(np.abs(a["push"]))),
                "peak_speed_deg_s": float(np.degrees(np.abs(a["v"])).max()),
                "repetitions": int(self.reps), "metrics": metrics}

    def teaching_record(self, every: int = 10) -> dict[str, Any]:
        """The taught motion (every `every`-th sample: 100 Hz at 1 kHz) and its maxima; the force is
        the therapist's net force at the sensor (the limb's weight, carried by the robot, removed)."""
        a = self.arrays()
        keep = a["phase"] == Phase.TEACHING.value
        if not keep.any():
            raise ValueError("nothing was taught")
        t, q, f = a["t"][keep], a["q"][keep], a["push"][keep]   # net of the limb weight the robot carries
        idx = slice(0, None, every)
        return {"t": (t[idx] - t[0]).tolist(), "q_deg": np.degrees(q[idx]).tolist(), "f_n": f[idx].tolist(),
                "max_force_n": float(np.max(np.abs(f))), "min_position_deg": float(np.degrees(q.min())),
                "max_position_deg": float(np.degrees(q.max()))}
