"""The interpolator's reference stream for an exercise plan.

Step k of the plant is plan time τ = (k − start_step)·dt. The stream gives
the guarded reference of each step with the plan's method (LSPB, linear,
pulse linear, cubic, quintic) or, for ``dynamic``, the method the
:class:`~rehab_control.core.interpolation.dynamic_switcher.MethodSwitcher`
picks from the PSTIL.

Which PSTIL (determinism): the interpolator computes reference k+1 when it
receives the joint state of step k, and the dynamic choice for it uses the
PSTIL *of step k*: eq. 1's features of step k are over the errors of steps
k−n … k−1, which the evaluator publishes as soon as it has state and
reference k−1, a full step earlier. The node waits for that message if it
is late, so the choice never depends on what happened to arrive first, and
the graph and the in-process runner give the same references. References 0
and 1 (before any PSTIL) use the level-0 method.

Before the plan starts and after it ends the reference holds the first/last
via point at rest (``Method.HOLD``). Every sample passes the reference
guard (joint limits and maximum step per period, pehlivan2013 eq. 11).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rehab_contracts.codes import METHOD_CODES, Method
from rehab_contracts.params import CheckedSettings, setting
from rehab_control.core.interpolation.dynamic_switcher import BumplessOffset, MethodSwitcher
from rehab_control.core.interpolation.linear import linear
from rehab_control.core.interpolation.lspb import lspb
from rehab_control.core.interpolation.plan import Plan, PlanError, check_extent, check_plan
from rehab_control.core.interpolation.pulse_linear import PulseLinear
from rehab_control.core.interpolation.pulse_readings import CONTROL as PULSE_CONTROL
from rehab_control.core.interpolation.pulse_readings import READINGS, PulseReading
from rehab_control.core.interpolation.splines import cubic, quintic
from rehab_control.core.reference_guard import ReferenceGuard
from rehab_control.core.reference_sample import ReferenceSample

CHUNK = 4096


@dataclass(frozen=True)
class PlanSettings(CheckedSettings):
    """The interpolator's parameters that shape a plan's trajectory (the
    interpolator node declares these fields as its parameters)."""

    lspb_blend_time_s: float = setting(0.5, "LSPB blend time when the plan gives none [s] (not given by pan2013)",
                                       1e-4, 1e3)
    lspb_acceleration: float = setting(0.0, "> 0: LSPB blends from this acceleration [rad/s^2] instead of the "
                                       "blend time", 0.0, 1e6)
    pulse_points_per_s: float = setting(0.0, "pulse linear (eq. 3): interpolation points per second, n_k = "
                                        "segment duration * this; 0 = the control rate", 0.0, 1e6)
    dwell_s: float = setting(0.5, "dynamic: a method stays at least this long after its level was last seen [s]",
                             0.0, 1e3)
    method_switch_s: float = setting(0.5, "dynamic: bumpless switch, the difference decays over this [s] (two "
                                     "periods of the pan2013 arm's 3.6 Hz PID mode, so a switch does not ring); "
                                     "0 = hard switch", 0.0, 100.0)
    dynamic_methods: tuple[str, str, str] = setting(
        ("lspb", "linear", "pulse_linear"), "dynamic: methods for no, small, large disturbance (pan2013)",
        choices=("lspb", "linear", "pulse_linear", "cubic", "quintic"))
    pulse_reading: str = setting(PULSE_CONTROL, "pulse linear: the reading of pan2013 eq. 3 (docs/pan2013.md "
                                 "'Readings'): the pulse as a fixed offset from the actual position or an "
                                 "increment that accumulates, per control step or per held interpolation point",
                                 choices=READINGS)
    max_plan_duration_s: float = setting(1800.0, "a plan (repetitions included) lasts at most this long [s]: "
                                         "it is checked at every control period before it runs", 1.0, 86400.0)

    def __post_init__(self) -> None:
        super().__post_init__()
        if len(self.dynamic_methods) != 3:
            raise ValueError("parameter dynamic_methods needs three methods (no, small, large disturbance)")


def build_trajectories(plan: Plan, settings: PlanSettings, dt: float) -> dict[str, object]:
    """Every trajectory the plan's method needs (dynamic: its three methods)."""
    names = list(settings.dynamic_methods) if plan.method == "dynamic" else [plan.method]
    out: dict[str, object] = {}
    blend = plan.blend_time_s if plan.blend_time_s > 0 else settings.lspb_blend_time_s
    for name in names:
        if name == "lspb":
            acc = settings.lspb_acceleration if settings.lspb_acceleration > 0 else None
            out[name] = lspb(plan.times, plan.positions, blend, acc)
        elif name == "linear":
            out[name] = linear(plan.times, plan.positions)
        elif name == "pulse_linear":
            pps = settings.pulse_points_per_s if settings.pulse_points_per_s > 0 else 1.0 / dt
            out[name] = PulseLinear(plan.times, plan.positions, pps)
        elif name == "cubic":
            out[name] = cubic(plan.times, plan.positions, plan.velocities)
        elif name == "quintic":
            out[name] = quintic(plan.times, plan.positions, plan.velocities, plan.accelerations)
        else:
            raise PlanError(f"unknown method '{name}'")
    return out


class PlanStream:
    """Reference stream of one plan (see the module docstring)."""

    def __init__(self, plan: Plan, guard: ReferenceGuard, dt: float, settings: PlanSettings | None = None,
                 start_step: int = 0) -> None:
        self.settings = settings or PlanSettings()
        self.guard = guard
        self.dt = float(dt)
        self.plan_id = plan.plan_id or f"plan_{plan.method}"
        self.load(plan, start_step)

    # ------------------------------------------------------------------ plan
    def load(self, plan: Plan, start_step: int = 0) -> None:
        """Check and take a new plan (raises PlanError and keeps the old one)."""
        check_extent(plan, self.guard.lower, self.guard.upper, self.settings.max_plan_duration_s)
        trajs = build_trajectories(plan, self.settings, self.dt)
        pulse = trajs.get("pulse_linear")
        delta = None
        reading = None
        if pulse is not None:
            steps = int(np.floor(plan.duration_s / self.dt + 1e-9)) + 2
            pps = self.settings.pulse_points_per_s if self.settings.pulse_points_per_s > 0 else 1.0 / self.dt
            reading = PulseReading(self.settings.pulse_reading, self.dt, pps)
            delta = reading.step_allowance(pulse.delta_at(np.arange(steps) * self.dt))
        check_plan(plan, self.guard.lower, self.guard.upper, self.guard.max_step, self.dt, trajs, delta)
        self.plan, self.trajectories, self.start_step = plan, trajs, int(start_step)
        self.pulse_reading = reading
        self.plan_id = plan.plan_id or f"plan_{plan.method}"
        self._cache: dict[str, tuple[int, dict[str, np.ndarray]]] = {}
        self.switcher = MethodSwitcher(tuple(self.settings.dynamic_methods), self.settings.dwell_s)
        self.offset = BumplessOffset(plan.n, self.settings.method_switch_s)
        self.current = self.settings.dynamic_methods[0] if plan.method == "dynamic" else plan.method
        self.switches = 0
        self.last_pstil_level = 0

    @property
    def needs_pstil(self) -> bool:
        return self.plan.method == "dynamic"

    # ------------------------------------------------------------------ sampling
    def _chunk(self, name: str, i: int) -> tuple[int, dict[str, list]]:
        c = i // CHUNK
        cached = self._cache.get(name)
        if cached is None or cached[0] != c:
            t = (c * CHUNK + np.arange(CHUNK)) * self.dt
            traj = self.trajectories[name]
            q, qd, qdd = traj.evaluate(t)
            data = {"q": q.tolist(), "qd": qd.tolist(), "qdd": qdd.tolist()}   # rows of floats
            if name == "pulse_linear":
                data["delta"] = traj.delta_at(t).tolist()
            cached = (c, data)
            self._cache[name] = cached
        return cached

    def raw(self, name: str, i: int, q_actual: list[float] | None) -> tuple[list[float], list[float], list[float]]:
        """Method ``name`` at plan step i (0 ≤ i·dt ≤ T), before the guard: (q, q̇, q̈), new lists."""
        c, data = self._chunk(name, i)
        j = i - c * CHUNK
        q = data["q"][j]
        if name == "pulse_linear":
            q = self.pulse_reading.apply(i, q, data["delta"][j], q_actual)
        return list(q), list(data["qd"][j]), list(data["qdd"][j])

    def sample(self, k: int, q_actual: np.ndarray | None = None, pstil=None):
        """The guarded reference of plant step k. ``pstil`` (an object with
        ``level``) is the PSTIL of step k−1 — the one known when reference k is
        computed on state k−1; None when there is none yet."""
        i = k - self.start_step
        t = i * self.dt
        end = math.floor(self.plan.duration_s / self.dt + 1e-9)
        if i < 0 or i > end:
            q = self.plan.positions[0] if i < 0 else self.plan.positions[-1]
            zero = np.zeros(self.plan.n)
            q, qd, qdd, clamped = self.guard.apply(q, zero, zero)
            return ReferenceSample(k, q, qd, qdd, Method.HOLD, clamped, repetition=self._rep(t))
        actual = None if q_actual is None else np.asarray(q_actual, dtype=float).tolist()
        if self.plan.method == "dynamic":
            if pstil is not None:
                self.last_pstil_level = int(pstil.level)
            name = self.switcher.update(t, self.last_pstil_level) if pstil is not None else self.current
            q, qd, qdd = self.raw(name, i, actual)
            if name != self.current:
                oq, oqd, oqdd = (np.array(x) for x in self.raw(self.current, i, actual))
                d, dd, ddd = self.offset.value(t)
                self.offset.start(t, oq + d - np.array(q), oqd + dd - np.array(qd), oqdd + ddd - np.array(qdd))
                self.current = name
                self.switches += 1
            d, dd, ddd = self.offset.value(t)
            d, dd, ddd = d.tolist(), dd.tolist(), ddd.tolist()
            joints = range(len(q))
            q, qd, qdd = [q[j] + d[j] for j in joints], [qd[j] + dd[j] for j in joints], [qdd[j] + ddd[j] for j in joints]
        else:
            name = self.plan.method
            q, qd, qdd = self.raw(name, i, actual)
        q, qd, qdd, clamped = self.guard.apply_floats(q, qd, qdd)
        return ReferenceSample(k, np.array(q), np.array(qd), np.array(qdd), METHOD_CODES[name], clamped,
                               repetition=self._rep(t))

    def _rep(self, t: float) -> int:
        if self.plan.rep_duration_s <= 0:
            return 0
        rep = int((t if t > 0.0 else 0.0) // self.plan.rep_duration_s)
        return rep if rep < self.plan.repetitions - 1 else self.plan.repetitions - 1


class PlanSource:
    """The interpolator's ``plan`` source: holds still until a plan is loaded,
    then streams it; a new plan replaces the current one only if it passes
    every check (else PlanError and the last safe plan goes on)."""

    def __init__(self, guard: ReferenceGuard, dt: float, settings: PlanSettings | None = None,
                 n: int | None = None) -> None:
        self.guard = guard
        self.dt = float(dt)
        self.settings = settings or PlanSettings()
        self.stream: PlanStream | None = None
        self.hold_q: np.ndarray | None = None
        self.n = n if n is not None else int(np.asarray(guard.lower).size)
        self.plan_id = "none"

    @property
    def needs_pstil(self) -> bool:
        return self.stream is not None and self.stream.needs_pstil

    @property
    def plan(self) -> Plan | None:
        return None if self.stream is None else self.stream.plan

    def set_plan(self, plan: Plan, start_step: int = 0) -> None:
        stream = PlanStream(plan, self.guard, self.dt, self.settings, start_step)  # raises PlanError
        self.stream = stream
        self.plan_id = stream.plan_id

    def sample(self, k: int, q_actual: np.ndarray | None = None, pstil=None):
        if self.stream is not None:
            return self.stream.sample(k, q_actual, pstil)
        if self.hold_q is None:
            if q_actual is not None:
                self.hold_q = np.asarray(q_actual, dtype=float).copy()
            else:
                self.hold_q = np.clip(np.zeros(self.n), self.guard.lower, self.guard.upper)
        zero = np.zeros(self.n)
        q, qd, qdd, clamped = self.guard.apply(self.hold_q, zero, zero)
        return ReferenceSample(k, q, qd, qdd, Method.HOLD, clamped)
