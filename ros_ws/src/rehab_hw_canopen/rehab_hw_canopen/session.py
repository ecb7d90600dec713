"""A whole session over emulated CiA 402 drives, in one process, in lockstep
(no ROS, no CLI): what ``rehab sim`` (rehab_tools.inprocess) runs on the
simulated plant, with the plant replaced by the CANopen component talking
to the emulated drives on python-can's virtual bus.

    step k:  driver.read: SYNC k -> the drives integrate period k-1, send TPDOs -> state k
             interpolator: reference k and k+1
             controller (rehab_control's ControllerCore): command k
             driver.write: RPDO per drive, target torque k

The emulated drives' motor is the node set's simulated plant (same
parameters, same seed), so :func:`compare_with_simulation` can put the two
runs side by side: the difference is the drives' quantisation (encoder
increments, velocity in increments per second, torque in per mille of rated
torque). The patient and the pedal's force sensor are not on the bus; the
emulator gives the patient the reference of the step and the controller
the pedal's reading, as the simulated plant does.
"""
from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import yaml

from rehab_contracts.hardware_interface import HardwareCommand, HardwareState
from rehab_contracts.robot_model import RobotModel
from rehab_control.core.controller_core import ControllerCore
from rehab_control.core.reference_stream import build_stream
from rehab_hw_canopen.config import CONFIG_DIR, parse_config
from rehab_hw_canopen.driver import CanopenHardware
from rehab_hw_canopen.emulator.robot import EmulatedRobot
from rehab_hw_sim.core.robots import resolve_robot_urdf
from rehab_hw_sim.core.simulation import PlantConfig
from rehab_tools.inprocess import CONTROLLER, EVALUATOR, INTERPOLATOR, PLANT, InProcessRun, node_parameters
from rehab_tools.nodeset import NodeSet, NodeSetError, load_nodeset

_channels = itertools.count()
#: heartbeat timeouts of a lockstep session [ms] (a loaded machine may pause a thread for long)
LOCKSTEP_HEARTBEAT_TIMEOUT_MS = 3000
LOCKSTEP_SDO_TIMEOUT_S = 2.0


def default_drives_config(robot: str) -> dict[str, Any]:
    """The shipped drives YAML of a robot (config/<robot>.yaml)."""
    path = CONFIG_DIR / f"{robot}.yaml"
    if not path.is_file():
        known = ", ".join(sorted(p.stem for p in CONFIG_DIR.glob("*.yaml")))
        raise NodeSetError(f"no shipped drives YAML for robot {robot!r} (shipped: {known}); give one")
    return yaml.safe_load(path.read_text())


def run_canopen_session(ns: NodeSet | str, duration_s: float | None = None, drives: Mapping[str, Any] | None = None,
                        overrides: list[str] | None = None, tpdo_timeout_s: float = 2.0) -> InProcessRun:
    """The node set's session with its plant behind emulated CANopen drives
    (lockstep: the TPDO wait is generous, `tpdo_timeout_s`)."""
    ns = load_nodeset(ns) if isinstance(ns, str) else ns
    if overrides:
        ns.apply_overrides(overrides)
    if any((n.package, n.executable) == EVALUATOR for n in ns.nodes):
        raise NodeSetError(f"node set '{ns.name}': the CANopen session runs no PSTIL evaluator")
    duration = duration_s if duration_s is not None else ns.duration_s
    if not duration or duration <= 0:
        raise NodeSetError("the session needs a positive duration")
    pp, cp, ip = (node_parameters(ns, *spec) for spec in (PLANT, CONTROLLER, INTERPOLATOR))
    rate = float(pp["rate_hz"])
    period_ns = int(round(1e9 / rate))
    dt = period_ns * 1e-9
    model = RobotModel.from_urdf_string(resolve_robot_urdf(pp["robot"]).read_text())
    n = model.nq
    raw = dict(drives) if drives is not None else default_drives_config(pp["robot"])
    raw["bus"] = f"virtual:rehab-session-{next(_channels)}"
    raw["tpdo_timeout_s"] = tpdo_timeout_s
    # lockstep is not realtime: the heartbeats only say the other side lives
    raw["sdo_timeout_s"] = max(float(raw.get("sdo_timeout_s", 0.5)), LOCKSTEP_SDO_TIMEOUT_S)
    raw["heartbeat"] = dict(raw.get("heartbeat") or {}, drive_timeout_ms=LOCKSTEP_HEARTBEAT_TIMEOUT_MS,
                            master_timeout_ms=LOCKSTEP_HEARTBEAT_TIMEOUT_MS)
    config = parse_config(raw, model.joint_names)
    plant = PlantConfig.from_params(pp, n, dt)
    core = ControllerCore.from_table(RobotModel.from_urdf_string(model.urdf), cp)
    stream = build_stream(RobotModel.from_urdf_string(model.urdf), ip, 1.0 / float(ip["rate_hz"]))
    if getattr(stream, "needs_pstil", False):
        raise NodeSetError(f"node set '{ns.name}': the dynamic strategy needs a PSTIL evaluator")
    ctrl_dt = 1.0 / float(cp["rate_hz"])
    uses_force = bool(cp["wrench_topic"]) and bool(pp["pedal_frame"])
    needs_force = uses_force and (core.compensate_voluntary or getattr(core.law, "uses_force", False))
    steps = int(round(duration * rate))
    shape = (steps + 1, n)
    out = {k: np.zeros(shape) for k in ("q", "v", "patient", "qd", "qd_dot", "qd_ddot", "tau", "tau_voluntary")}
    method = np.zeros(steps + 1, dtype=int)
    effort = np.zeros(shape)             # the drives' torque actual 0x6077 (applied over the last period)
    with EmulatedRobot(model, plant, config) as robot:
        hw = CanopenHardware(model, config, dt)
        state, command = HardwareState.for_info(hw.info), HardwareCommand.for_info(hw.info)
        try:
            hw.on_configure()
            hw.on_activate()
            refs = {}
            for k in range(steps + 1):
                t = (k * period_ns) * 1e-9
                hw.read(t, dt, state)
                pedal = robot.pedal_force()
                q, v = state.position.copy(), state.velocity.copy()
                if k == 0:
                    refs[0] = stream.sample(0, q)
                refs[k + 1] = stream.sample(k + 1, q)
                r = refs.pop(k)
                c = core.step(t, ctrl_dt, q, v, r.q, r.qd, r.qdd, pedal if needs_force else None)
                out["q"][k], out["v"][k], out["patient"][k] = q, v, robot.sim.patient_torque
                effort[k] = state.effort
                out["qd"][k], out["qd_dot"][k], out["qd_ddot"][k] = r.q, r.qd, r.qdd
                out["tau"][k], out["tau_voluntary"][k] = c.tau, c.tau_voluntary
                method[k] = r.method
                if k < steps:
                    finite = all(map(math.isfinite, c.tau.tolist()))
                    command.effort[:] = c.tau if finite else 0.0
                    command.brakes = not finite
                    robot.reference = (r.q, r.qd, r.qdd)
                    hw.write(t, dt, command)
        finally:
            hw.shutdown()
    return InProcessRun(joint_names=list(model.joint_names), t=np.arange(steps + 1) * dt, method=method,
                        extras={"quick_stops": list(hw.quick_stops), "faults": [str(f) for f in hw.faults],
                                "effort": effort,
                                "encoder_resolution_rad": [a.scaling.resolution for a in hw.axes]},
                        **out)


@dataclass
class Comparison:
    """Tracking of the CANopen run vs the simulated plant's, per joint."""

    joint_names: list[str]
    resolution_rad: list[float]            # one encoder increment at each joint
    rms_sim: list[float]
    rms_can: list[float]
    mae_sim: list[float]
    mae_can: list[float]
    mae_after_sim: list[float]
    mae_after_can: list[float]
    max_position_difference: list[float]   # max_k |q_can(k) - q_sim(k)|

    def within_counts(self, counts: float = 1.0) -> bool:
        """Every tracking figure within `counts` encoder increments of the simulated plant's."""
        for j, res in enumerate(self.resolution_rad):
            for a, b in ((self.rms_sim, self.rms_can), (self.mae_sim, self.mae_can),
                         (self.mae_after_sim, self.mae_after_can)):
                if abs(a[j] - b[j]) > counts * res:
                    return False
        return True

    def lines(self) -> list[str]:
        out = []
        for j, name in enumerate(self.joint_names):
            res = self.resolution_rad[j]
            out.append(f"{name}: RMS {self.rms_sim[j]:.3e} vs {self.rms_can[j]:.3e} rad, MAE {self.mae_sim[j]:.3e} "
                       f"vs {self.mae_can[j]:.3e}, MAE after {self.mae_after_sim[j]:.3e} vs "
                       f"{self.mae_after_can[j]:.3e} (sim vs CANopen; one increment {res:.3e} rad); max |Δq| "
                       f"{self.max_position_difference[j] / res:.2f} increments")
        return out


def compare_with_simulation(sim: InProcessRun, can: InProcessRun, after_s: float = 9.0) -> Comparison:
    """The two runs' tracking figures (rehab_analysis.metrics) side by side."""
    from rehab_analysis.metrics import mae, mae_after, rms

    if sim.q.shape != can.q.shape:
        raise ValueError(f"the runs differ in length: {sim.q.shape} vs {can.q.shape}")
    es, ec = sim.q - sim.qd, can.q - can.qd
    after = after_s if sim.t[-1] > after_s else 0.0
    return Comparison(
        joint_names=list(sim.joint_names), resolution_rad=list(can.extras["encoder_resolution_rad"]),
        rms_sim=rms(es).tolist(), rms_can=rms(ec).tolist(), mae_sim=mae(es).tolist(), mae_can=mae(ec).tolist(),
        mae_after_sim=mae_after(sim.t, es, after).tolist(), mae_after_can=mae_after(can.t, ec, after).tolist(),
        max_position_difference=np.abs(sim.q - can.q).max(axis=0).tolist())
