"""A node set for any fixed-base serial robot, from its URDF alone.

``rehab up --robot URDF`` (and ``rehab sim --robot``) builds the set here
instead of reading one of ``nodesets/*.yaml``:

- **start pose**: the URDF's zero moved inside the limits (by
  ``margin_share`` of each range), or the pose given (refused when outside);
- **exercise**: a plan through via points on every joint (or the ones
  named): start -> +excursion -> -excursion -> start, repeated, quintic
  (C², zero velocity at each reversal: ``rehab_control``'s splines), each
  segment as long as the slowest joint needs to stay under
  ``speed_share`` of its velocity limit (and ``max_speed_rad_s``);
- **plant**: neutral - no model error (scales 1), no friction, no patient,
  no force sensor unless ``pedal_frame`` is given;
- **safe hold**: the plant's hold PD made stable on the lightest joint
  (:func:`hold_gains`);
- **gains** from the robot's own mass matrix M(q0) at the start pose, so the
  same defaults track a 2 kg and a 20 kg arm: computed torque gets the
  error dynamics ë + 2ζω ė + ω² e = 0 (kp = ω², kv = 2ζω: M0 is in the
  law, zhang2011 eq. 8); PD laws get the same bandwidth per joint through
  its inertia, kp_i = ω² M_ii(q0), kv_i = 2ζω M_ii(q0) (each joint a
  second-order system of inertia M_ii, the coupling neglected);
- **nodes**: plant, controller, interpolator, robot_state (the ``/tf``
  broadcaster) and recorder, composed in one process like the shipped sets.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rehab_contracts.params import params_of, setting, settings_from
from rehab_contracts.robot_model import RobotModel
from rehab_contracts.topics import PEDAL_SENSOR
from rehab_contracts.urdf_description import LimitFill
from rehab_hw_sim.core.robots import complete_urdf, source_urdf, write_completed
from rehab_tools.nodeset import NodeSet, NodeSetError, NodeSpec

QUINTIC_PEAK_VELOCITY = 1.875
"""Peak speed of a rest-to-rest quintic over Δ in T: 1.875 Δ/T (15/8)."""
QUINTIC_PEAK_ACCELERATION = 10.0 / math.sqrt(3.0)
"""... and its peak acceleration: (10/√3) Δ/T² ≈ 5.77 Δ/T²."""
GAIN_LAWS = ("computed_torque", "computed_torque_rbf", "pd", "pd_gravity", "pid_gravity")
"""The laws whose kp/kv this module sets (the others keep their table's defaults)."""


@dataclass
class RobotExercise:
    """How the generic set moves a robot and tunes its controller (``--robot-set NAME=VALUE``)."""

    law: str = setting("computed_torque", "control law", choices=GAIN_LAWS)
    bandwidth_hz: float = setting(3.0, "closed-loop bandwidth ω/2π of the error dynamics [Hz]", 0.05, 50.0)
    damping_ratio: float = setting(1.0, "ζ of the error dynamics (1 = critically damped)", 0.1, 5.0)
    excursion_rad: float = setting(0.3, "how far each revolute joint moves from the start pose, each way [rad]",
                                   0.0, 3.2)
    excursion_m: float = setting(0.02, "how far each prismatic joint moves, each way [m]", 0.0, 1.0)
    margin_share: float = setting(0.05, "stay this share of each joint's range inside its limits", 0.0, 0.45)
    speed_share: float = setting(0.5, "peak speed at most this share of each joint's velocity limit", 0.01, 1.0)
    max_speed_rad_s: float = setting(0.8, "... and at most this [rad/s] (prismatic: a tenth of it in m/s)", 0.01,
                                     100.0)
    max_acceleration_rad_s2: float = setting(4.0, "peak acceleration at most this [rad/s^2] (prismatic: a tenth "
                                             "in m/s^2)", 0.01, 1e3)
    min_segment_s: float = setting(1.0, "no segment of the plan shorter than this [s]", 0.05, 100.0)
    repetitions: int = setting(2, "repetitions of the plan", 1, 1000)
    settle_s: float = setting(1.0, "the session runs this long after the plan ends [s]", 0.0, 60.0)
    hold_damping_step: float = setting(0.5, "plant safe hold: kd dt / min M_ii, the damping the lightest joint gets "
                                       "per period with the torque held (stable below 2, monotone below 1)", 0.01,
                                       1.0)
    hold_damping_ratio: float = setting(0.5, "plant safe hold: ζ of the heaviest joint (sets kp = (kd / 2ζ)² / "
                                        "max M_ii)", 0.05, 5.0)


@dataclass
class RobotPlan:
    """What :func:`robot_nodeset` derived (for the report and the tests)."""

    urdf_path: Path
    model: RobotModel
    q0: np.ndarray
    via_points: np.ndarray          # (K, n)
    times_s: np.ndarray             # (K,)
    kp: np.ndarray
    kv: np.ndarray
    duration_s: float
    warnings: list[str]
    law: str = ""


def parse_settings(items: list[str], cls=RobotExercise):
    """``NAME=VALUE`` items -> the settings dataclass (NodeSetError on an unknown name or a bad value)."""
    import yaml

    declared = {q.name: q for q in params_of(cls)}
    values = {}
    for item in items:
        key, sep, raw = item.partition("=")
        if not sep or key not in declared:
            raise NodeSetError(f"{item!r}: expected NAME=VALUE with NAME one of {', '.join(sorted(declared))}")
        values[key] = yaml.safe_load(raw)
        reason = declared[key].check(values[key])
        if reason:
            raise NodeSetError(f"{item!r}: {reason}")
    try:
        return settings_from(cls, values)
    except (TypeError, ValueError) as exc:
        raise NodeSetError(str(exc)) from exc


def start_pose(model: RobotModel, given: list[float] | None, margin_share: float) -> np.ndarray:
    """`given` (checked inside the limits), else the URDF's zero moved inside the
    limits by `margin_share` of each finite range."""
    lo, hi = _inner_limits(model, margin_share)
    if given:
        q0 = np.asarray(given, dtype=float)
        if q0.shape != (model.nq,):
            raise NodeSetError(f"--start needs {model.nq} values ({', '.join(model.joint_names)}), got {q0.size}")
        out = [f"{n}={v:g}" for n, v, a, b in zip(model.joint_names, q0, model.lower, model.upper, strict=True)
               if not a <= v <= b]
        if out:
            raise NodeSetError(f"--start outside the joint limits: {', '.join(out)}")
        return q0
    return np.clip(np.zeros(model.nq), lo, hi)


def _inner_limits(model: RobotModel, margin_share: float) -> tuple[np.ndarray, np.ndarray]:
    span = model.upper - model.lower
    margin = np.where(np.isfinite(span), margin_share * span, 0.0)
    return model.lower + margin, model.upper - margin


def via_points(model: RobotModel, q0: np.ndarray, moving: list[int], s: RobotExercise) -> np.ndarray:
    """start, start + up, start - down, start: each moving joint by its excursion,
    less where its (inner) limit is nearer."""
    lo, hi = _inner_limits(model, s.margin_share)
    ex = np.array([s.excursion_m if k == "prismatic" else s.excursion_rad for k in model.joint_kinds])
    up = np.zeros(model.nq)
    down = np.zeros(model.nq)
    for i in moving:
        up[i] = max(0.0, min(ex[i], hi[i] - q0[i]))
        down[i] = max(0.0, min(ex[i], q0[i] - lo[i]))
    if not np.any(up + down > 0):
        raise NodeSetError("no joint can move: the start pose is at the (inner) limits of every joint named")
    return np.array([q0, q0 + up, q0 - down, q0])


def segment_times(model: RobotModel, points: np.ndarray, s: RobotExercise) -> np.ndarray:
    """Cumulative times [s]: each segment long enough for every joint's peak speed
    and acceleration on a quintic to stay under the limits of :class:`RobotExercise`."""
    linear = np.array([0.1 if k == "prismatic" else 1.0 for k in model.joint_kinds])
    vmax = np.minimum(s.speed_share * model.velocity_limit, s.max_speed_rad_s * linear)
    amax = s.max_acceleration_rad_s2 * linear
    times = [0.0]
    for a, b in zip(points[:-1], points[1:], strict=True):
        d = np.abs(b - a)
        t = max(s.min_segment_s, float(np.max(QUINTIC_PEAK_VELOCITY * d / vmax)),
                float(np.max(np.sqrt(QUINTIC_PEAK_ACCELERATION * d / amax))))
        times.append(round(times[-1] + t, 3))
    return np.array(times)


def gains(model: RobotModel, q0: np.ndarray, s: RobotExercise) -> tuple[np.ndarray, np.ndarray]:
    """kp, kv for `s.law` from M(q0) (module docstring)."""
    w = 2.0 * math.pi * s.bandwidth_hz
    kp, kv = np.full(model.nq, w * w), np.full(model.nq, 2.0 * s.damping_ratio * w)
    if s.law in ("pd", "pd_gravity", "pid_gravity"):
        inertia = np.diag(model.mass_matrix(q0))
        kp, kv = kp * inertia, kv * inertia
    return kp, kv


def hold_gains(model: RobotModel, q0: np.ndarray, s: RobotExercise, dt: float) -> tuple[float, float]:
    """The plant's safe-hold PD (one kp, kd for every joint) for this robot.

    The hold torque is computed once per period and held (ZOH), so its
    damping is an explicit velocity feedback: v <- v (1 - kd dt / M_ii) per
    period, stable only for kd dt / M_ii < 2. The shipped robots' kd = 100
    N m s/rad (a 15 kg thigh) is 6x that on a UR5's 0.017 kg m² wrist, which
    then chatters at its torque limit. So kd = hold_damping_step min M_ii / dt
    and kp = (kd / 2ζ)² / max M_ii (the heaviest joint damped with ζ, the
    lighter ones more), never above the plant's defaults (2000, 100)."""
    inertia = np.diag(model.mass_matrix(q0))
    kd = min(100.0, s.hold_damping_step * float(inertia.min()) / dt)
    kp = min(2000.0, (kd / (2.0 * s.hold_damping_ratio)) ** 2 / float(inertia.max()))
    return kp, kd


def robot_nodeset(robot: str, joints: list[str] | None = None, start: list[float] | None = None,
                  exercise: RobotExercise | None = None, fill: LimitFill | None = None,
                  pedal_frame: str = "", out_dir: Path | None = None) -> tuple[NodeSet, RobotPlan]:
    """The generic node set for `robot` (a URDF path, a built-in name or
    package://...) and what it derived. NodeSetError names what is wrong
    (an unknown joint, a start pose outside the limits, a link without inertia)."""
    s = exercise or RobotExercise()
    try:
        src = source_urdf(robot)
        xml, warnings = complete_urdf(src.read_text(encoding="utf-8"), fill,
                                      mesh_dirs=list(src.resolve().parents)[:6])
        model = RobotModel.from_urdf_string(xml)
    except ValueError as exc:
        raise NodeSetError(f"robot {robot}: {exc}") from exc
    path = write_completed(src, xml) if out_dir is None else _write(out_dir / f"{src.stem}.urdf", xml)
    names = list(model.joint_names)
    if joints:
        unknown = [j for j in joints if j not in names]
        if unknown:
            raise NodeSetError(f"--joints: no joint {', '.join(unknown)} in {src.name} (it has {', '.join(names)}; "
                               f"followed mimic joints: {', '.join(model.mimic_joints) or 'none'})")
    moving = [names.index(j) for j in joints] if joints else list(range(model.nq))
    q0 = start_pose(model, start, s.margin_share)
    points = via_points(model, q0, moving, s)
    times = segment_times(model, points, s)
    kp, kv = gains(model, q0, s)
    hold_kp, hold_kd = hold_gains(model, q0, s, 1.0 / _plant_default("rate_hz"))
    duration = round(float(times[-1]) * s.repetitions + s.settle_s, 3)
    uses_pedal = bool(pedal_frame)
    if uses_pedal:
        model.frame_id(pedal_frame)  # ValueError naming the frames
    nodes = [
        NodeSpec("plant", "rehab_hw_sim", "plant", {
            "robot": str(path), "initial_positions": q0.tolist(), "mass_scale": 1.0, "coriolis_scale": 1.0,
            "gravity_scale": 1.0, "viscous_friction": 0.0, "patient_share": 0.0, "pedal_frame": pedal_frame,
            "force_sensor": "contact", "wrench_sensor": PEDAL_SENSOR, "hold_kp": hold_kp, "hold_kd": hold_kd,
            "wait_subscribers": 4}),
        NodeSpec("controller", "rehab_control", "controller", {
            "law": s.law, "kp": kp.tolist(), "kv": kv.tolist(), "compensate_voluntary": False,
            "wrench_topic": "/rehab/wrench/pedal" if uses_pedal else "", "sensor_frame": pedal_frame or "",
            "wait_subscribers": 2}),
        NodeSpec("interpolator", "rehab_control", "interpolator", {
            "source": "plan", "method": "quintic", "plan_id": f"{src.stem}_via_points",
            "plan_positions": points.ravel().tolist(), "plan_times_s": times.tolist(),
            "plan_repetitions": int(s.repetitions), "wait_subscribers": 2}),
        NodeSpec("robot_state", "rehab_hw_sim", "robot_state_broadcaster", {"wait_subscribers": 1}),
        NodeSpec("recorder", "rehab_bag", "recorder", {}),
    ]
    ns = NodeSet(f"robot_{_slug(src.stem)}", f"{src.name}: {model.nq} joints, quintic via points, {s.law}, "
                 "neutral plant", nodes, duration, None,
                 {"loop": ["recorder", "plant", "controller", "interpolator", "robot_state"]})
    return ns, RobotPlan(path, model, q0, points, times, kp, kv, duration, warnings, s.law)


def _plant_default(name: str):
    from rehab_hw_sim.plant_parameters import PARAMETERS

    return next(p.default for p in PARAMETERS if p.name == name)


def _slug(name: str) -> str:
    return "".join(c if c.isalnum() or c == "_" else "_" for c in name)


def _write(path: Path, xml: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(xml, encoding="utf-8")
    return path


def describe(plan: RobotPlan) -> list[str]:
    """Lines for the user: the robot, the start pose, the plan and the gains."""
    m = plan.model
    unit = m.position_units
    kinds = ", ".join(f"{n} [{k}]" for n, k in zip(m.joint_names, m.joint_kinds, strict=True))
    lines = [f"robot {plan.urdf_path.name}: {m.nq} joints ({kinds})"]
    if m.mimic_joints:
        lines.append("followed, not commanded: " + ", ".join(f"{j} = {mul:g} x {lead} + {off:g}"
                                                          for j, (lead, mul, off) in m.mimic_joints.items()))
    lines.append("start pose: " + ", ".join(f"{v:.4g} {u}" for v, u in zip(plan.q0, unit, strict=True)))
    lines.append(f"plan: {len(plan.via_points)} via points, times {plan.times_s.tolist()} s, "
                 f"{plan.duration_s:g} s session")
    lines.append(f"gains ({plan.law}) kp " + ", ".join(f"{k:.4g}" for k in plan.kp) + "; kv "
                 + ", ".join(f"{k:.4g}" for k in plan.kv))
    linear = [n for n, k in zip(m.joint_names, m.joint_kinds, strict=True) if k == "prismatic"]
    if linear:
        lines.append(f"prismatic: {', '.join(linear)} - their MAE/SAE/RMS below are in m, MAT in N, MART in N/s")
    lines += [f"URDF: {w}" for w in plan.warnings]
    return lines
