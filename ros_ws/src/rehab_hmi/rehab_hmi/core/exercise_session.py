"""One exercise, step by step: the HMI's mode state machine (akdogan2011
section 5), without ROS.

Every step it takes the joint state and the two force sensors, checks the
safety supervisor, advances the exercise's phase, and returns the reference
for the next step, a new controller mode when the phase changes, and
whether the plant must engage its emergency stop. The hmi node and the
in-process runner (rehab_tools.exercise_sim) call the same code.

Phases (entry -> exit):

- passive: ``moving`` (PID along an LSPB start -> end -> start, repetitions
  times, at the set speed; the reference never leaves the ROM) -> done when
  the path has ended and the limb settled.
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
  1, 2: controlled) -> ``reinit`` (force limits: PID back to the start) ->
  ``stopped`` (latched until the therapist resets; the session ends).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rehab_contracts.limb_split import split_model
from rehab_contracts.motion_profile import Path
from rehab_contracts.robot_model import RobotModel
from rehab_hmi.core.exercise_plan import ExerciseSpec, ModeSpec
from rehab_hmi.core.rules import DEG, JOINTS
from rehab_hmi.core.supervisor import Limits, Stop, Supervisor, controlled_stop_reference

PATH_ACCEL_DEG_S2 = 100.0      # LSPB blend acceleration of the HMI's position paths (not given: ours)
REP_BAND_DEG = 3.0             # a repetition: within this of the far end, then of the start
SETTLE_S = 0.5                 # passive: hold at the end of the path before finishing
SENSOR_FRAMES = {"thigh": "thigh_sensor", "calf": "calf_sensor"}


@dataclass
class StepOut:
    reference: tuple[np.ndarray, np.ndarray, np.ndarray]
    mode: ModeSpec | None = None
    estop: str | None = None
    finished: bool = False
    events: list[str] = field(default_factory=list)


class ExerciseSession:
    def __init__(self, spec: ExerciseSpec, model: RobotModel, dt: float = 0.001,
                 teaching: dict | None = None, taught_max_force_n: float | None = None) -> None:
        if list(model.joint_names) != list(JOINTS):
            raise ValueError(f"the HMI drives Physiotherobot's joints {JOINTS}, the model has {model.joint_names}")
        self.spec, self.model, self.dt = spec, model, dt
        self.rules = spec.rules
        self.ex = self.rules.exercise(spec.exercise)
        self.j = spec.j
        self.robot, self.limb, self.has_limb = split_model(model)
        cats = {e: self.rules.stop_category(e) for e in self.rules.data["safety"]["events"]}
        self.supervisor = Supervisor(Limits(spec.force_limit_n, spec.speed_limit, spec.rom, spec.rom_margin), cats)
        self.ramp_s = float(self.rules.data["safety"]["stop_ramp_s"])
        self.hold = np.array(spec.start_pose(), dtype=float)
        self.phase = "idle"
        self.mode: ModeSpec | None = None
        self.limb_gravity = 0.0
        self.t0 = 0.0
        self.path: Path | None = None
        self.anchor: tuple[float, float] | None = None
        self.stop_state: dict[str, Any] = {}
        self.reps = 0
        self.at_end = False
        self.pushed = False
        self.phase_t = 0.0
        self.finished = False
        self.outcome = "running"
        self.reason = ""
        self.log: dict[str, list] = {k: [] for k in ("t", "q", "v", "qd", "f", "push", "phase")}
        self.switches: list[dict] = []
        self.events: list[str] = []
        self.teaching = teaching
        self.last_ref = None
        self.taught_force_limit: float | None = None
        if spec.exercise in ("replay", "reactive"):
            if not teaching:
                raise ValueError(f"{spec.exercise} needs a stored teaching")
            self.taught_t = np.asarray(teaching["t"], dtype=float)
            self.taught_q = np.asarray(teaching["q_deg"], dtype=float) * DEG
            mf = taught_max_force_n if taught_max_force_n is not None else float(np.max(np.abs(teaching["f_n"])))
            margin = self.rules.data["robototherapy"]["force_limit_margin"]
            self.taught_force_limit = min(spec.force_limit_n, margin * max(mf, 1.0))
            self.taught_limits = (float(self.taught_q.min()), float(self.taught_q.max()))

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

    def enter(self, phase: str, t: float) -> None:
        self.phase, self.phase_t = phase, t
        self.events.append(f"{t:.3f} s: {phase}")

    def path_to(self, t: float, q_from: float, q_to: float, speed: float | None = None,
                via: list[float] | None = None) -> Path:
        pts = [q_from, q_to] + (via or [])
        return Path(pts, speed or self.spec.speed, PATH_ACCEL_DEG_S2 * DEG, 0.0, t0=t)

    def ref(self, qj: float, vj: float = 0.0, aj: float = 0.0):
        q = self.hold.copy()
        v = np.zeros_like(q)
        a = np.zeros_like(q)
        q[self.j], v[self.j], a[self.j] = qj, vj, aj
        return q, v, a

    def taught_sample(self, t: float) -> tuple[float, float]:
        tt = self.taught_t
        period = tt[-1] - tt[0]
        if period <= 0:
            return float(self.taught_q[0]), 0.0
        u = min(max(t, 0.0), period) + tt[0]
        qv = float(np.interp(u, tt, self.taught_q))
        h = 0.02
        vv = float((np.interp(min(u + h, tt[-1]), tt, self.taught_q) - np.interp(max(u - h, tt[0]), tt,
                                                                              self.taught_q)) / (2 * h))
        return qv, vv

    # ------------------------------------------------------------------ start
    def start(self, t: float, q: np.ndarray) -> StepOut:
        """The first mode and reference; refuses (ValueError) when the supervisor does."""
        reason = self.supervisor.may_start()
        if reason:
            raise ValueError(reason)
        s, ex = self.spec, self.spec.exercise
        self.t0 = t
        qj = float(q[self.j])
        if ex == "passive":
            pts = [s.rom[1], s.rom[0]] * s.repetitions
            self.path = self.path_to(t, qj, s.rom[0], via=pts) if abs(qj - s.rom[0]) > 1e-3 else \
                Path([s.rom[0]] + pts, s.speed, PATH_ACCEL_DEG_S2 * DEG, 0.0, t0=t)
            mode = s.pid_mode("moving")
            self.enter("moving", t)
        elif ex in ("active", "isotonic", "isokinetic", "teach"):
            mode = s.impedance_mode("teaching" if ex == "teach" else "free", level_impedance=ex == "isotonic",
                                    iso=ex == "isokinetic")
            self.anchor = (qj, 0.0)
            self.enter("teaching" if ex == "teach" else "free", t)
        elif ex == "active_assistive":
            mode = s.impedance_mode("impedance")
            self.anchor = (qj, 0.0)
            self.enter("impedance", t)
        elif ex == "isometric":
            mode = s.impedance_mode("approach")
            self.anchor = (qj, 0.0)
            self.enter("approach", t)
        elif ex == "replay":
            q0 = float(self.taught_q[0])
            self.path = self.path_to(t, qj, q0, speed=self.ex_assist_speed())
            mode = s.pid_mode("to_start")
            self.enter("to_start", t)
        elif ex == "reactive":
            mode = s.impedance_mode("assist", stiffness_override=float(self.ex["assist_stiffness_nm_rad"]))
            self.enter("assist", t)
        else:
            raise ValueError(f"unknown exercise {ex}")
        self.set_mode(mode, t)
        return StepOut(self.ref(qj), mode=mode, events=list(self.events))

    def ex_assist_speed(self) -> float:
        ex = self.rules.exercise("active_assistive")
        return float(ex["assist_speed_deg_s"]) * DEG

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
        if self.phase in ("stopping", "reinit", "stopped"):
            ref, m2, e2 = self.stop_step(t, qj, push)
            out_mode = m2 or out_mode
            estop = e2 or estop
        elif not self.finished:
            ref, m2 = self.exercise_step(t, qj, vj, push)
            out_mode = m2 or out_mode
        if ref is None:   # finished: hold the last reference
            ref = self.last_ref if self.last_ref is not None else self.ref(qj)
        self.last_ref = ref
        self.log["t"].append(t)
        self.log["q"].append(qj)
        self.log["v"].append(vj)
        self.log["qd"].append(float(ref[0][self.j]))
        self.log["f"].append(f)
        self.log["push"].append(push)
        self.log["phase"].append(self.phase)
        return StepOut(ref, mode=out_mode, estop=estop, finished=self.finished, events=self.events[n_events:])

    def anchor_ref(self, qj: float):
        tau_a = float(self.ex.get("anchor_tau_s", 0.05))
        qa, _ = self.anchor
        va = (qj - qa) / tau_a
        qa = qa + self.dt * va
        self.anchor = (qa, va)
        return self.ref(qa, va, 0.0)

    def count_reps(self, qj: float) -> None:
        band = REP_BAND_DEG * DEG
        a, b = self.spec.rom
        if not self.at_end and (qj - b) * self.spec.direction >= -band:
            self.at_end = True
        elif self.at_end and (qj - a) * self.spec.direction <= band:
            self.at_end = False
            self.reps += 1
            self.events.append(f"repetition {self.reps}")

    def finish(self, outcome: str, reason: str = "") -> None:
        if not self.finished:
            self.finished, self.outcome, self.reason = True, outcome, reason
            if self.phase != "stopped":
                self.phase = "done"
            self.events.append(f"finished: {outcome}{' (' + reason + ')' if reason else ''}")

    def exercise_step(self, t: float, qj: float, vj: float, push: float):
        s, ex = self.spec, self.spec.exercise
        mode = None
        if ex == "passive":
            qd, vd, ad = self.path.sample(t)
            seg = self.path.segment_index(t)
            self.reps = min(s.repetitions, max(0, (seg - 1) // 2 if abs(self.path.points[0] - s.rom[0]) > 1e-3
                                                else seg // 2))
            if t >= self.path.t_end + SETTLE_S:
                self.reps = s.repetitions
                self.finish("completed")
            return self.ref(qd, vd, ad), None
        if ex in ("active", "isotonic", "isokinetic", "teach"):
            self.count_reps(qj)
            if ex == "isokinetic":
                holding = abs(vj) >= 0.98 * s.speed
                if holding and self.phase == "free":
                    self.enter("holding", t)
                elif not holding and self.phase == "holding" and abs(vj) < 0.5 * s.speed:
                    self.enter("free", t)
            limit = s.request.duration_s
            if ex == "teach":   # the therapist's duration, else the therapist's repetitions
                if (limit and t - self.t0 >= limit) or (not limit and self.reps >= s.repetitions):
                    self.finish("completed")
            elif self.reps >= s.repetitions:
                self.finish("completed")
            elif limit and t - self.t0 >= limit:
                self.finish("timeout", f"{self.reps} of {s.repetitions} repetitions in {limit:g} s")
            return self.anchor_ref(qj), None
        if ex == "active_assistive":
            a, b = s.rom
            d = s.direction
            tf = float(self.ex.get("force_filter_s", 0.0))
            self.push_f = push if getattr(self, "push_f", None) is None or tf <= 0 else \
                self.push_f + self.dt / (tf + self.dt) * (push - self.push_f)
            push = self.push_f
            if self.phase == "impedance":
                moved = (qj - a) * d >= float(self.ex["assist_after_move_deg"]) * DEG
                if moved and push * d >= float(self.ex["assist_after_force_n"]):
                    self.pushed = True
                reached = (qj - b) * d >= -1.0 * DEG
                if reached or (self.pushed and push * d < 0.0):
                    self.events.append(f"{t:.3f} s: patient force {push:.2f} N at {math.degrees(qj):.1f} deg: "
                                       + ("end reached" if reached else "dropped below zero: position control"))
                    self.switch_point = {"t": t, "q_deg": math.degrees(qj), "push_n": push, "reached": reached}
                    self.path = self.path_to(t, qj, b, speed=self.ex_assist_speed(), via=[a])
                    self.enter("assist", t)
                    mode = self.set_mode(s.pid_mode("assist", gains_from="active_assistive"), t)
                    self.pushed = False
                    return self.ref(*self.path.sample(t)), mode
                return self.anchor_ref(qj), None
            qd, vd, ad = self.path.sample(t)
            if self.phase == "assist" and self.path.segment_index(t) >= 1:
                self.enter("return", t)
            if t >= self.path.t_end + 0.2:
                self.reps += 1
                self.events.append(f"repetition {self.reps}")
                if self.reps >= s.repetitions:
                    self.finish("completed")
                    return self.ref(qd, vd, ad), None
                self.anchor = (qj, 0.0)
                self.enter("impedance", t)
                mode = self.set_mode(s.impedance_mode("impedance"), t)
                return self.anchor_ref(qj), mode
            return self.ref(qd, vd, ad), None
        if ex == "isometric":
            a, b = s.rom
            at_limit = abs(qj - b) <= float(self.ex["at_limit_deg"]) * DEG and abs(vj) <= float(
                self.ex["still_deg_s"]) * DEG
            if self.phase == "approach" and at_limit:
                self.enter("settle", t)
            elif self.phase == "settle":
                if not at_limit:
                    self.enter("approach", t)
                elif t - self.phase_t >= float(self.ex["load_delay_s"]):
                    self.enter("load", t)
                    mode = self.set_mode(s.impedance_mode("load", load=True), t)
                    self.load_start = t
            elif self.phase == "load" and t - self.phase_t >= float(self.ex["hold_s"]):
                self.enter("release", t)
                mode = self.set_mode(s.impedance_mode("release"), t)
                self.reps += 1
            elif self.phase == "release" and t - self.phase_t >= 0.5:
                if self.reps >= s.repetitions:
                    self.finish("completed")
                else:
                    self.enter("approach", t)
            limit = s.request.duration_s
            if limit and t - self.t0 >= limit and not self.finished:
                self.finish("timeout", f"phase {self.phase} after {limit:g} s")
            return self.anchor_ref(qj), mode
        if ex == "replay":
            if self.phase == "to_start":
                qd, vd, ad = self.path.sample(t)
                if t >= self.path.t_end + 0.2:
                    self.enter("replay", t)
                    self.replay_t0 = t
                return self.ref(qd, vd, ad), None
            period = float(self.taught_t[-1] - self.taught_t[0])
            k = int((t - self.replay_t0) // period) if period > 0 else s.repetitions
            if k >= s.repetitions:
                self.reps = s.repetitions
                self.finish("completed")
                return self.ref(float(self.taught_q[-1])), None
            self.reps = k
            qd, vd = self.taught_sample(t - self.replay_t0 - k * period)
            return self.ref(qd, vd), None
        if ex == "reactive":
            period = float(self.taught_t[-1] - self.taught_t[0])
            if self.phase == "assist":
                tt = t - self.t0
                k = int(tt // period) if period > 0 else s.repetitions
                if k >= s.repetitions:
                    self.reps = s.repetitions
                    self.finish("completed")
                    return self.ref(float(self.taught_q[-1])), None
                self.reps = k
                qd, vd = self.taught_sample(tt - k * period)
                if tt > 0.1 and abs(vd) > 1e-3 and math.copysign(1.0, vd) * push < -float(self.ex["resist_force_n"]):
                    lim = self.taught_limits[1] if vd > 0 else self.taught_limits[0]
                    self.events.append(f"{t:.3f} s: patient resists ({push:.1f} N): drive to the taught limit "
                                       f"{math.degrees(lim):.1f} deg")
                    self.path = self.path_to(t, qj, lim, speed=self.ex_assist_speed(), via=[float(self.taught_q[0])])
                    self.enter("drive", t)
                    mode = self.set_mode(s.pid_mode("drive", gains_from="reactive"), t)
                    return self.ref(*self.path.sample(t)), mode
                return self.ref(qd, vd), None
            qd, vd, ad = self.path.sample(t)
            if self.phase == "drive" and self.path.segment_index(t) >= 1:
                self.enter("return", t)
            if t >= self.path.t_end + 0.2:
                self.reps += 1
                self.finish("completed")
            return self.ref(qd, vd, ad), None
        raise ValueError(ex)

    # ------------------------------------------------------------------ stops
    def on_stop(self, stop: Stop, t: float, qj: float, vj: float):
        self.events.append(f"{t:.3f} s: STOP category {stop.category} ({stop.event}): {stop.reason}")
        mode = None
        estop = None
        self.stop_state = {"t": t, "q": qj, "v": vj, "stop": stop}
        if stop.category == 0:
            estop = f"{stop.event}: {stop.reason}"
            self.enter("stopped", t)
            self.finish("stopped", f"category 0 ({stop.event}): {stop.reason}")
        else:
            self.enter("stopping", t)
            mode = self.set_mode(self.spec.pid_mode("stopping", gains_from="passive"), t)
        return mode, estop

    def stop_step(self, t: float, qj: float, push: float = 0.0):
        st = self.stop_state
        stop: Stop = st["stop"]
        mode, estop = None, None
        if self.phase == "stopping":
            tt = t - st["t"]
            qd, vd, ad = controlled_stop_reference(st["q"], st["v"], self.ramp_s, tt)
            if tt >= self.ramp_s + 0.1:
                if stop.category == 1:
                    estop = f"category 1 stop after the controlled stop ({stop.event}): {stop.reason}"
                    self.enter("stopped", t)
                    self.finish("stopped", f"category 1 ({stop.event}): {stop.reason}")
                elif stop.event in ("force_limit", "taught_force_limit"):
                    start = self.spec.rom[0] if self.spec.exercise not in ("replay", "reactive") else \
                        float(self.taught_q[0])
                    self.path = self.path_to(t, qd, start, speed=self.ex_assist_speed())
                    st["hold"] = start
                    self.enter("reinit", t)
                else:
                    st["hold"] = qd
                    self.enter("stopped", t)
                    self.finish("stopped", f"category 2 ({stop.event}): {stop.reason}")
            return self.ref(qd, vd, ad), mode, estop
        if self.phase == "reinit":
            limit = self.spec.force_limit_n    # the device's limit (the taught one stopped the therapy)
            if abs(push) > limit:
                # the patient still pushes too hard: do not drive against them, hold where the limb is
                st["hold"] = qj
                self.events.append(f"{t:.3f} s: re-initialisation aborted, force {abs(push):.1f} N above "
                                   f"{limit:.1f} N: held at {math.degrees(qj):.1f} deg")
                self.enter("stopped", t)
                self.finish("stopped", f"category 2 ({stop.event}): {stop.reason}; re-initialisation aborted at "
                            f"{math.degrees(qj):.1f} deg (force {abs(push):.1f} N)")
                return self.ref(qj), mode, estop
            qd, vd, ad = self.path.sample(t)
            if t >= self.path.t_end + 0.3:
                self.enter("stopped", t)
                self.finish("stopped", f"category 2 ({stop.event}): {stop.reason}; position re-initialised")
            return self.ref(qd, vd, ad), mode, estop
        return self.ref(st.get("hold", st["q"])), mode, estop

    def emergency_stop(self, t: float, requester: str, reason: str) -> StepOut:
        stop = self.supervisor.emergency_button(t, requester, reason)
        qj = self.log["q"][-1] if self.log["q"] else float(self.hold[self.j])
        mode, estop = self.on_stop(stop, t, qj, 0.0) if stop else (None, None)
        return StepOut(self.ref(qj), mode=mode, estop=estop, finished=self.finished)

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
        if s.exercise in ("passive", "replay"):
            moving = np.isin(a["phase"], ["moving", "replay"])
            if moving.any():
                metrics["max_tracking_error_deg"] = float(np.max(np.abs(np.degrees(a["q"] - a["qd"])[moving])))
        if s.exercise == "isometric":
            load = a["phase"] == "load"
            if load.any():
                f = np.abs(a["f"][load])
                tail = f[len(f) // 2:]
                metrics.update(load_force_n=s.load_force_n, mean_force_n=float(tail.mean()),
                               angle_change_deg=float(np.ptp(q[load])))
        if s.exercise in ("isotonic", "active", "isokinetic", "teach"):
            v = a["v"]
            ex_phase = np.isin(a["phase"], ["free", "holding", "teaching"])
            fl = (v > 0.3 * s.speed) & ex_phase
            ext = (v < -0.3 * s.speed) & ex_phase
            metrics["peak_force_positive_motion_n"] = float(np.max(np.abs(a["f"][fl]))) if fl.any() else None
            metrics["peak_force_negative_motion_n"] = float(np.max(np.abs(a["f"][ext]))) if ext.any() else None
        if s.exercise == "isokinetic":
            hold = a["phase"] == "holding"
            if hold.any():
                sp = np.degrees(np.abs(a["v"][hold]))
                metrics.update(holding_speed_min_deg_s=float(sp.min()), holding_speed_max_deg_s=float(sp.max()),
                               holding_speed_p5_deg_s=float(np.percentile(sp, 5)),
                               holding_speed_p95_deg_s=float(np.percentile(sp, 95)),
                               holding_s=float(hold.sum() * self.dt))
        if s.exercise == "active_assistive" and hasattr(self, "switch_point"):
            metrics["switch"] = self.switch_point
        return {"rom_min_deg": float(q.min()), "rom_max_deg": float(q.max()),
                "peak_force_n": float(np.max(np.abs(a["f"]))), "peak_net_force_n": float(np.max(np.abs(a["push"]))), "peak_speed_deg_s": float(np.degrees(np.abs(a["v"])).max()),
                "repetitions": int(self.reps), "metrics": metrics}

    def teaching_record(self, every: int = 10) -> dict[str, Any]:
        """The taught motion (every `every`-th sample: 100 Hz at 1 kHz) and its maxima; the force is
        the therapist's net force at the sensor (the limb's weight, carried by the robot, removed)."""
        a = self.arrays()
        keep = a["phase"] == "teaching"
        if not keep.any():
            raise ValueError("nothing was taught")
        t, q, f = a["t"][keep], a["q"][keep], a["push"][keep]   # net of the limb weight the robot carries
        idx = slice(0, None, every)
        return {"t": (t[idx] - t[0]).tolist(), "q_deg": np.degrees(q[idx]).tolist(), "f_n": f[idx].tolist(),
                "max_force_n": float(np.max(np.abs(f))), "min_position_deg": float(np.degrees(q.min())),
                "max_position_deg": float(np.degrees(q.max()))}
