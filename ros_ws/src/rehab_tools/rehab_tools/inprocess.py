"""The in-process batch runner: a node set's cores driven without ROS.

It builds the plant simulation, the interpolator's reference stream and the
controller core from exactly the parameters the node set gives its nodes
(node defaults from their ``PARAMETERS`` tables, then the set's file, then
``--set`` overrides), and calls them in the order the lockstep graph does:

    step k:  plant measures state k (encoder, pedal)        -> /joint_states, wrench
             interpolator: reference k (first state only) and k+1
                           (dynamic strategy: with the PSTIL of step k)
             controller: command k from state k, reference k, wrench k
             evaluator (when the set has one): PSTIL k+1 from state k and reference k
             plant: step k with command k and the patient on reference k

(the composed graph's loop manager updates the evaluator before the
controller, :data:`rehab_contracts.loop_roles.ROLES`; no output of either
is read by the other within a step, the PSTIL k+1 first by the interpolator
at step k+1, so the two orders give the same numbers). The cores are called
here directly, not through that table: each takes its own arguments.

So a run here and the recorded graph run of the same set agree to round-off
(tested to 1e-9 rad); this is the tool for parameter sweeps and seeds.
"""
from __future__ import annotations

import importlib
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rehab_contracts.params import settings_from
from rehab_contracts.robot_model import RobotModel
from rehab_control.core.controller_core import ControllerCore
from rehab_control.core.pstil.evaluator import PstilEvaluator, PstilSettings
from rehab_control.core.reference_stream import build_stream
from rehab_hw_sim.core.robots import resolve_robot_urdf
from rehab_hw_sim.core.simulation import PlantConfig, PlantSimulation
from rehab_tools.nodeset import NodeSet, NodeSetError

PLANT = ("rehab_hw_sim", "plant")
CONTROLLER = ("rehab_control", "controller")
INTERPOLATOR = ("rehab_control", "interpolator")
EVALUATOR = ("rehab_control", "pstil_evaluator")
PERIOD_NS = 1_000_000


@dataclass
class InProcessRun:
    """Per step k = 0..N (what the graph's bag holds on the same topics)."""

    joint_names: list[str]
    t: np.ndarray                  # [s]
    q: np.ndarray                  # /joint_states position (encoder)
    v: np.ndarray                  # /joint_states velocity
    qd: np.ndarray                 # /rehab/reference
    qd_dot: np.ndarray
    qd_ddot: np.ndarray
    method: np.ndarray
    tau: np.ndarray                # /rehab/command effort
    tau_voluntary: np.ndarray      # controller's estimate of the patient's torque
    patient: np.ndarray            # /rehab/patient/effort (ground truth)
    extras: dict[str, Any] = field(default_factory=dict)
    tau_applied: np.ndarray | None = None  # steps 0..N-1: what the plant applied (the next state's effort)
    # extras: "safety_events"; with an evaluator "rho_max" and "level" (index k = the PSTIL of step k,
    # k = 0..N+1 as on /rehab/pstil, 0 before the first); "disturbance_episodes" (the plant's)


def node_parameters(ns: NodeSet, package: str, executable: str) -> dict[str, Any]:
    """Defaults of the node's declared parameters overlaid with the set's."""
    spec = next((n for n in ns.nodes if (n.package, n.executable) == (package, executable)), None)
    if spec is None:
        raise NodeSetError(f"node set '{ns.name}' has no {package}/{executable} node")
    mod = importlib.import_module(spec.module)
    params = {p.name: p.default for p in mod.PARAMETERS}
    params.update(spec.parameters)
    return params


#: what the reference stream is given as the limb's position at step k: f(controller core, measured q)
StreamPosition = Callable[[ControllerCore, np.ndarray], np.ndarray]


def run_inprocess(ns: NodeSet, duration_s: float | None = None, overrides: list[str] | None = None,
                  stream_position: StreamPosition | None = None) -> InProcessRun:
    """One run of the node set. ``stream_position`` (a study's reading; the
    graph's interpolator always gets the measured position) replaces the
    position the reference stream sees — e.g. pulse linear's sign against
    the impedance-shaped reference instead of the bare linear point."""
    if overrides:
        ns.apply_overrides(overrides)
    duration = duration_s if duration_s is not None else ns.duration_s
    if not duration or duration <= 0:
        raise NodeSetError("the in-process runner needs a positive duration")
    pp = node_parameters(ns, *PLANT)
    cp = node_parameters(ns, *CONTROLLER)
    ip = node_parameters(ns, *INTERPOLATOR)
    has_evaluator = any((n.package, n.executable) == EVALUATOR for n in ns.nodes)
    ep = node_parameters(ns, *EVALUATOR) if has_evaluator else None
    rate = float(pp["rate_hz"])
    period_ns = int(round(1e9 / rate))
    dt = period_ns * 1e-9
    model = RobotModel.from_urdf_string(resolve_robot_urdf(pp["robot"]).read_text())
    n = model.nq
    sim = PlantSimulation(model, PlantConfig.from_params(pp, n, dt))
    # The controller and the interpolator load the URDF the plant publishes:
    # their own model instance, as in the graph.
    ctrl_model = RobotModel.from_urdf_string(model.urdf)
    core = ControllerCore.from_table(ctrl_model, cp)
    stream = build_stream(RobotModel.from_urdf_string(model.urdf), ip, 1.0 / float(ip["rate_hz"]))
    ctrl_dt = 1.0 / float(cp["rate_hz"])
    uses_force = bool(cp["wrench_topic"]) and bool(pp["pedal_frame"])
    evaluator = PstilEvaluator(n, settings_from(PstilSettings, ep)) if ep is not None else None
    needs_pstil = bool(getattr(stream, "needs_pstil", False))
    if needs_pstil and evaluator is None:
        raise NodeSetError(f"node set '{ns.name}': the dynamic strategy needs a pstil_evaluator node")

    steps = int(round(duration * rate))
    shape = (steps + 1, n)
    tau, tau_voluntary = np.zeros(shape), np.zeros(shape)
    # The plant's and the stream's arrays are new every step: kept as they come, stacked at the end.
    rows: dict[str, list[np.ndarray]] = {k: [] for k in ("q", "v", "patient", "qd", "qd_dot", "qd_ddot",
                                                         "effort")}
    q_rows, v_rows, patient_rows = rows["q"], rows["v"], rows["patient"]
    qd_rows, qd_dot_rows, qd_ddot_rows = rows["qd"], rows["qd_dot"], rows["qd_ddot"]
    method = np.zeros(steps + 1, dtype=int)
    rho = np.zeros(steps + 2)
    level = np.zeros(steps + 2, dtype=int)
    pstil: dict[int, Any] = {}
    refs: dict[int, Any] = {}
    needs_force = uses_force and (core.compensate_voluntary or getattr(core.law, "uses_force", False))
    for k in range(steps + 1):
        m = sim.measure()
        seen = m.q if stream_position is None else stream_position(core, m.q)
        if k == 0:
            refs[0] = stream.sample(0, seen)
        refs[k + 1] = stream.sample(k + 1, seen, pstil.pop(k, None)) if needs_pstil and k >= 1 \
            else stream.sample(k + 1, seen)
        r = refs.pop(k)
        # (the graph's wrench message carries the same float64 values)
        c = core.step((k * period_ns) * 1e-9, ctrl_dt, m.q, m.v, r.q, r.qd, r.qdd,
                      m.pedal_force.copy() if needs_force else None)
        q_rows.append(m.q)
        rows["effort"].append(m.effort)
        v_rows.append(m.v)
        patient_rows.append(m.patient_torque)
        qd_rows.append(r.q)
        qd_dot_rows.append(r.qd)
        qd_ddot_rows.append(r.qdd)
        tau[k], tau_voluntary[k] = c.tau, c.tau_voluntary
        method[k] = r.method
        if evaluator is not None:
            s = evaluator.update(k, m.q - r.q, m.v - r.qd)
            rho[k + 1], level[k + 1] = s.rho_max, s.level
            if needs_pstil:
                pstil[k + 1] = s
        if k < steps:
            sim.step(c.tau if all(map(math.isfinite, c.tau.tolist())) else None, (r.q, r.qd, r.qdd))
    out = {k: np.array(v, dtype=float).reshape(shape) for k, v in rows.items()}
    out["tau_applied"] = out.pop("effort")[1:]
    out.update(tau=tau, tau_voluntary=tau_voluntary)
    extras: dict[str, Any] = {"safety_events": list(sim.safety.events),
                              "disturbance_episodes": sim.disturbance.describe()}
    if evaluator is not None:
        extras.update(rho_max=rho, level=level)
    return InProcessRun(joint_names=list(model.joint_names), t=np.arange(steps + 1) * period_ns * 1e-9,
                        method=method, extras=extras, **out)
