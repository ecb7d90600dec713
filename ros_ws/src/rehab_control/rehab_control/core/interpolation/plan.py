"""An exercise plan as the interpolator uses it: via points, times, method.

The HMI sends a ``rehab_msgs/ExercisePlan`` (or the interpolator's
parameters give one); :func:`make_plan` turns its fields into a
:class:`Plan` with SI arrays in the robot's joint order, and
:func:`check_plan` rejects anything the interpolator must not run:

- via points outside the joint limits (less the guard's margin) or outside
  the plan's own range of motion (``rom_min``/``rom_max``): unreachable;
- a plan longer than its bound (``max_duration_s``, repetitions included):
  the checks sample every control period of it, so its length is bounded
  before anything is allocated (a waypoint at t = 2e9 s is refused, not a
  14.6 TiB array);
- NaN/inf anywhere, fewer than two via points, zero or negative segment
  durations (or no durations and no speed);
- a trajectory that, sampled at the control period, leaves the limits
  (splines can overshoot) or steps further than the guard's maximum step per
  period (pehlivan2013 eq. 11), pulse linear's pulse included;
- an LSPB whose blends do not fit in its segments, a repeated plan that does
  not end where it starts.

No rclpy here: the node converts the message, the in-process runner and the
tests call the same functions.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from rehab_contracts.codes import INTERPOLATION_METHODS
from rehab_contracts.params import CheckedSettings, setting

#: what a plan may ask for: an interpolation method, or the dynamic switcher (pan2013)
METHODS = INTERPOLATION_METHODS + ("dynamic",)


class PlanError(ValueError):
    """A plan the interpolator refuses (the message says why)."""


@dataclass
class Plan:
    """Via points of one repetition, expanded over the repetitions.

    ``times`` [s] are relative to the plan's start (times[0] == 0),
    ``positions`` [rad] have shape (K, n) in the robot's joint order;
    ``velocities``/``accelerations`` are the waypoints' own (None when the
    plan gives none: the method chooses them).
    """

    joint_names: list[str]
    times: np.ndarray
    positions: np.ndarray
    method: str = "lspb"
    velocities: np.ndarray | None = None
    accelerations: np.ndarray | None = None
    blend_time_s: float = 0.0          # LSPB blend time, 0 = the interpolator's default
    repetitions: int = 1
    rep_duration_s: float = 0.0        # duration of one repetition (set by make_plan)
    plan_id: str = ""
    rom_min: np.ndarray | None = None
    rom_max: np.ndarray | None = None
    extras: dict = field(default_factory=dict)

    @property
    def duration_s(self) -> float:
        return float(self.times[-1])

    @property
    def n(self) -> int:
        return int(self.positions.shape[1])


def _finite(name: str, a: np.ndarray) -> None:
    if not np.all(np.isfinite(a)):
        raise PlanError(f"{name} contains NaN or inf")


def _column_order(joint_names: Sequence[str], model_joint_names: Sequence[str]) -> tuple[list[str], list[int]]:
    names = list(joint_names) or list(model_joint_names)
    if sorted(names) != sorted(model_joint_names) or len(set(names)) != len(names):
        raise PlanError(f"plan joints {names} do not match the robot's {list(model_joint_names)}")
    return names, [names.index(j) for j in model_joint_names]


def _via_points(positions: Sequence[Sequence[float]], n: int, order: list[int]) -> np.ndarray:
    pos = np.asarray(positions, dtype=float)
    if pos.ndim != 2 or pos.shape[1] != n:
        raise PlanError(f"each via point needs {n} positions, got shape {pos.shape}")
    if pos.shape[0] < 2:
        raise PlanError(f"a plan needs at least two via points, got {pos.shape[0]}")
    _finite("via point positions", pos)
    return pos[:, order]


def _per_point(values: Sequence[Sequence[float]] | None, what: str, k: int, n: int,
               order: list[int]) -> np.ndarray | None:
    """Waypoint velocities or accelerations, reordered; None when not given."""
    if values is None:
        return None
    a = np.asarray(values, dtype=float)
    if a.size == 0:
        return None
    if a.shape != (k, n):
        raise PlanError(f"{what} need shape {(k, n)}, got {a.shape}")
    _finite(what, a)
    return a[:, order]


def _times(times: Sequence[float] | None, pos: np.ndarray, speed: float) -> np.ndarray:
    """Each via point's time from start; from `speed` when none are given."""
    t = np.zeros(pos.shape[0]) if times is None or len(times) == 0 else np.asarray(times, dtype=float)
    if t.shape != (pos.shape[0],):
        raise PlanError(f"{pos.shape[0]} via points but {t.size} times")
    _finite("times", t)
    if not math.isfinite(speed) or speed < 0:
        raise PlanError(f"speed must be finite and >= 0, got {speed}")
    if np.all(t == 0.0):
        if speed <= 0:
            raise PlanError("the plan has neither waypoint times nor a speed")
        durations = np.max(np.abs(np.diff(pos, axis=0)), axis=1) / speed
        t = np.concatenate(([0.0], np.cumsum(durations)))
    if t[0] < 0:
        raise PlanError(f"the first waypoint time {t[0]} is negative")
    return t


def _prepend_start(t: np.ndarray, pos: np.ndarray, vel: np.ndarray | None, acc: np.ndarray | None,
                   start_position: Sequence[float] | None):
    """A first waypoint after time 0 is reached from the current position."""
    if t[0] <= 0:
        return t, pos, vel, acc
    if start_position is None:
        raise PlanError("the first waypoint is after time 0 and there is no current position to start from")
    start = np.asarray(start_position, dtype=float).reshape(1, -1)
    if start.shape[1] != pos.shape[1]:
        raise PlanError(f"start position needs {pos.shape[1]} values, got {start.shape[1]}")
    z = np.zeros_like(start)
    return (np.concatenate(([0.0], t)), np.concatenate((start, pos)),
            None if vel is None else np.concatenate((z, vel)), None if acc is None else np.concatenate((z, acc)))


def _repeat(t: np.ndarray, pos: np.ndarray, vel: np.ndarray | None, acc: np.ndarray | None, reps: int):
    """The via points of `reps` repetitions of one (which must end where it starts)."""
    if reps <= 1:
        return t, pos, vel, acc
    if not np.allclose(pos[0], pos[-1], atol=1e-9, rtol=0):
        raise PlanError("a repeated plan must end where it starts")
    rep_duration = float(t[-1])

    def rep(a: np.ndarray | None) -> np.ndarray | None:
        return None if a is None else np.concatenate([a] + [a[1:]] * (reps - 1))

    t = np.concatenate([t] + [t[1:] + r * rep_duration for r in range(1, reps)])
    return t, rep(pos), rep(vel), rep(acc)


def _rom(values: Sequence[float], what: str, n: int, order: list[int]) -> np.ndarray | None:
    a = np.asarray(list(values), dtype=float)
    if a.size == 0:
        return None
    if a.shape != (n,):
        raise PlanError(f"{what} needs {n} values, got {a.size}")
    _finite(what, a)
    return a[order]


def make_plan(joint_names: Sequence[str], model_joint_names: Sequence[str], positions: Sequence[Sequence[float]],
              times: Sequence[float] | None = None, *, method: str = "lspb", speed: float = 0.0,
              velocities: Sequence[Sequence[float]] | None = None,
              accelerations: Sequence[Sequence[float]] | None = None, blend_time_s: float = 0.0,
              repetitions: int = 1, plan_id: str = "", rom_min: Sequence[float] = (),
              rom_max: Sequence[float] = (), start_position: Sequence[float] | None = None,
              max_duration_s: float = math.inf) -> Plan:
    """A :class:`Plan` from plain fields (an ExercisePlan's, or parameters).

    ``joint_names`` order the columns of ``positions``; they are reordered to
    ``model_joint_names``. Times are each waypoint's time from start; when
    they are all zero (or missing) and ``speed`` > 0, each segment lasts
    max |Δq| / speed. A first waypoint later than 0 is reached from
    ``start_position`` (the current reference, as ros2_control's joint
    trajectory controller does), which is then prepended at time 0. Raises
    :class:`PlanError` with the reason.
    """
    if method not in METHODS:
        raise PlanError(f"unknown method '{method}'; methods are {list(METHODS)}")
    names, order = _column_order(joint_names, model_joint_names)
    n = len(names)
    pos = _via_points(positions, n, order)
    vel = _per_point(velocities, "waypoint velocities", pos.shape[0], n, order)
    acc = _per_point(accelerations, "waypoint accelerations", pos.shape[0], n, order)
    t, pos, vel, acc = _prepend_start(_times(times, pos, speed), pos, vel, acc, start_position)
    d = np.diff(t)
    if np.any(d <= 0):
        bad = int(np.flatnonzero(d <= 0)[0])
        raise PlanError(f"segment {bad} has a zero or negative duration ({d[bad]:g} s)")
    if not math.isfinite(blend_time_s) or blend_time_s < 0:
        raise PlanError(f"blend time must be finite and >= 0, got {blend_time_s}")
    reps = max(1, int(repetitions))
    rep_duration = float(t[-1])
    check_duration(rep_duration * reps, max_duration_s)
    t, pos, vel, acc = _repeat(t, pos, vel, acc, reps)
    return Plan(list(model_joint_names), t, pos, method, vel, acc, float(blend_time_s), reps, rep_duration,
                plan_id, _rom(rom_min, "rom_min", n, order), _rom(rom_max, "rom_max", n, order))


def check_duration(duration_s: float, max_duration_s: float) -> None:
    """Raise :class:`PlanError` when a plan lasts longer than its bound."""
    if not duration_s <= max_duration_s:
        raise PlanError(f"the plan lasts {duration_s:.6g} s, longer than the {max_duration_s:g} s a plan may "
                        "last (max_plan_duration_s)")


def check_extent(plan: Plan, lower: np.ndarray, upper: np.ndarray, max_duration_s: float) -> tuple[np.ndarray,
                                                                                                   np.ndarray]:
    """Raise :class:`PlanError` unless the plan is short enough and every
    via point is inside the limits and the plan's range of motion: checked
    before any trajectory is built or sampled. Returns the range (lo, hi)."""
    check_duration(plan.duration_s, max_duration_s)
    lo, hi = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    if plan.rom_min is not None:
        lo = np.maximum(lo, plan.rom_min)
    if plan.rom_max is not None:
        hi = np.minimum(hi, plan.rom_max)
    out = (plan.positions < lo - 1e-12) | (plan.positions > hi + 1e-12)
    if np.any(out):
        i, j = (int(x[0]) for x in np.nonzero(out))
        raise PlanError(f"via point {i} of joint {plan.joint_names[j]} at {plan.positions[i, j]:.4g} rad is "
                        f"unreachable: outside [{lo[j]:.4g}, {hi[j]:.4g}] rad")
    return lo, hi


#: samples a plan's check evaluates at once (its memory stays bounded however long the plan is)
CHECK_CHUNK = 65536


def _scan(traj, duration_s: float, steps: int, dt: float, lo: np.ndarray, hi: np.ndarray,
          pulse_delta: np.ndarray | None, name: str):
    """One trajectory sampled at every period (and at its end), chunk by
    chunk: its first sample outside [lo, hi] as (t, q, joint) or None, and
    its largest step per joint (plus pulse linear's 2 δ_k). Raises
    PlanError when a sample is not finite."""
    n = lo.size
    worst = np.zeros(n)
    outside = None
    finite = True
    prev = None
    for start in range(0, steps, CHECK_CHUNK):
        t = np.arange(start, min(start + CHECK_CHUNK, steps)) * dt
        if start + CHECK_CHUNK >= steps and t[-1] < duration_s:
            t = np.append(t, duration_s)
        q, _, _ = traj.evaluate(t)
        finite = finite and bool(np.all(np.isfinite(q)))
        bad = (q < lo - 1e-9) | (q > hi + 1e-9)
        if outside is None and np.any(bad):
            i, j = (int(x[0]) for x in np.nonzero(bad))
            outside = (float(t[i]), float(q[i, j]), j)
        joined = q if prev is None else np.concatenate((prev, q))
        step = np.abs(np.diff(joined, axis=0))
        if pulse_delta is not None and step.size:
            first = start - 1 if prev is not None else 0     # global index of this chunk's first step
            step = step + 2.0 * pulse_delta[first: first + step.shape[0]]
        if step.size:
            worst = np.maximum(worst, np.max(step, axis=0))
        prev = q[-1:]
    if not finite:
        raise PlanError(f"the {name} trajectory is not finite")
    return outside, worst


def check_plan(plan: Plan, lower: np.ndarray, upper: np.ndarray, max_step: np.ndarray, dt: float,
               trajectories: dict[str, "object"], pulse_delta: np.ndarray | None = None) -> None:
    """Raise :class:`PlanError` unless every via point is reachable and every
    sampled trajectory of ``trajectories`` (method name -> object with
    ``evaluate(t) -> (q, qd, qdd)``) stays in the limits with steps of at most
    ``max_step`` per period ``dt`` (pehlivan2013 eq. 11). ``pulse_delta``
    (per step of the plan, shape (N, n)) is pulse linear's δ_k, which can add
    up to 2 δ_k to one step when the pulse changes sign. The plan's extent
    (:func:`check_extent`) is checked first."""
    lo, hi = check_extent(plan, lower, upper, math.inf)
    steps = int(math.floor(plan.duration_s / dt + 1e-9)) + 1
    max_step = np.broadcast_to(np.asarray(max_step, dtype=float), (plan.n,))
    for name, traj in trajectories.items():
        delta = pulse_delta if name == "pulse_linear" else None
        outside, worst = _scan(traj, plan.duration_s, steps, dt, lo, hi, delta, name)
        if outside is not None:
            t, q, j = outside
            raise PlanError(f"the {name} trajectory reaches {q:.4g} rad on joint {plan.joint_names[j]} at "
                            f"t = {t:.3f} s, outside [{lo[j]:.4g}, {hi[j]:.4g}] rad")
        if np.any(worst > max_step + 1e-12):
            j = int(np.argmax(worst / max_step))
            raise PlanError(f"the {name} trajectory steps {worst[j]:.4g} rad in one period on joint "
                            f"{plan.joint_names[j]}, above the maximum {max_step[j]:.4g} rad "
                            f"({max_step[j] / dt:.4g} rad/s; pehlivan2013 eq. 11)")


@dataclass(frozen=True)
class PlanParameters(CheckedSettings):
    """The plan the interpolator's ``plan_*`` parameters give (an ExercisePlan
    on /rehab/plan replaces it), and the method of a plan that names none."""

    method: str = setting("lspb", "plan method (when the plan does not name one): lspb, linear, pulse_linear "
                          "(pan2013 eq. 3), cubic, quintic, dynamic (pan2013)", choices=METHODS)
    plan_positions: tuple[float, ...] = setting((), "via points of the parameter plan, flattened (K x joints) "
                                                "[rad]; [] = none until an ExercisePlan arrives")
    plan_times_s: tuple[float, ...] = setting((), "time from start of each via point [s] (first 0); [] = from "
                                              "plan_speed")
    plan_speed: float = setting(0.0, "joint speed for a plan without times [rad/s]", 0.0, 1e3)
    plan_blend_time_s: float = setting(0.0, "LSPB blend time of the parameter plan [s]; 0 = lspb_blend_time_s",
                                       0.0, 1e3)
    plan_repetitions: int = setting(1, "repetitions of the parameter plan (it must end where it starts)",
                                    1, 1000000)
    plan_id: str = setting("", "id of the parameter plan (in every reference)")
    plan_rom_min: tuple[float, ...] = setting((), "range of motion the parameter plan must stay in, per joint "
                                              "[rad]; [] = joint limits")
    plan_rom_max: tuple[float, ...] = setting((), "range of motion, upper ends [rad]; [] = joint limits")

    def make(self, model_joint_names: Sequence[str], max_duration_s: float = math.inf) -> Plan | None:
        """The parameter plan in the robot's joint order, or None when it
        has no via points (raises PlanError)."""
        if not self.plan_positions:
            return None
        n = len(model_joint_names)
        if len(self.plan_positions) % n:
            raise PlanError(f"plan_positions has {len(self.plan_positions)} values, not a multiple of the {n} "
                            "joints")
        return make_plan(model_joint_names, model_joint_names, np.reshape(self.plan_positions, (-1, n)),
                         list(self.plan_times_s), method=self.method, speed=self.plan_speed,
                         blend_time_s=self.plan_blend_time_s, repetitions=self.plan_repetitions,
                         plan_id=self.plan_id, rom_min=self.plan_rom_min, rom_max=self.plan_rom_max,
                         max_duration_s=max_duration_s)
