"""An emulated robot: one CiA 402 drive per joint on one CAN bus, sharing
one physics — the simulated plant's (:class:`~rehab_hw_sim.core.simulation.
PlantSimulation`: the "real" plant's scaled dynamics and friction, RK4, the
patient's voluntary torque and disturbances, the pedal sensor).

At every SYNC the robot integrates the period that ends there with the
torque each drive applied (the target torques received since the last
SYNC, clipped to each drive's max torque), exactly as
``PlantSimulation.step`` does without its safety layer (that layer sits
above the hardware component, in the plant); then every drive samples
position, velocity and torque and sends its synchronous TPDOs. A joint
whose drive is not in OPERATION_ENABLED (switched off, quick stop, fault)
has its holding brake engaged; the brakes of a robot act together, so one
drive off brakes every joint (v = 0, q held), as the simulated plant's
brakes do. The integration period is the drives' communication cycle
period 0x1006, which the master writes at configure time.

The patient is not on the bus: who runs the emulator in-process may set
:attr:`EmulatedRobot.reference` (qd, qd_dot, qd_ddot) before each SYNC for
the patient to follow, and read the pedal sensor with :meth:`pedal_force`.
"""
from __future__ import annotations

import logging
import threading
import time
from collections.abc import Mapping

import canopen
import numpy as np

from rehab_contracts.robot_model import RobotModel
from rehab_hw_canopen import cia402 as od
from rehab_hw_canopen.bus import NOTIFIER_CYCLE_S, open_bus
from rehab_hw_canopen.config import CanopenConfig, DriveConfig
from rehab_hw_canopen.emulator.drive import DriveOptions, EmulatedDrive
from rehab_hw_canopen.od_check import load_od
from rehab_hw_canopen.units import AxisScaling
from rehab_hw_sim.core.integrator import rk4_step_floats
from rehab_hw_sim.core.simulation import PlantConfig, PlantSimulation

log = logging.getLogger(__name__)
SYNC_COB_ID = 0x80
MONITOR_PERIOD_S = 0.001


def scaling_for(drive: DriveConfig) -> AxisScaling:
    """A drive entry's joint ↔ drive units (its rated torque: the YAML's, else the EDS default 0x6076)."""
    rated = drive.rated_torque_mnm
    if rated is None:
        rated = float(load_od(drive.eds, drive.node_id)[od.MOTOR_RATED_TORQUE].default)
    return drive.scaling(rated)


class EmulatedRobot:
    """The drives of `config` on `bus` (a spec or an open python-can bus), moving one simulated plant."""

    def __init__(self, model: RobotModel, plant: PlantConfig, config: CanopenConfig, bus: str | object | None = None,
                 options: Mapping[str, DriveOptions] | None = None, omit: tuple[str, ...] = ()) -> None:
        self.model, self.config = model, config
        self.sim = PlantSimulation(model, plant)
        self.default_dt = plant.dt
        options = dict(options or {})
        self.drives: list[EmulatedDrive] = [
            EmulatedDrive(d.node_id, d.eds, scaling_for(d), options.get(d.joint)) for d in config.drives]
        # joints whose drive is absent (never answers): its drive exists, off the bus
        self.present = [drive for d, drive in zip(config.drives, self.drives, strict=True) if d.joint not in omit]
        self._bus_spec = bus if isinstance(bus, str) or bus is None else None
        self._bus = None if self._bus_spec is not None or bus is None else bus
        self.network: canopen.Network | None = None
        self.reference: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self.lock = threading.Lock()
        self.syncs = 0
        self.braked = True
        self._stop = threading.Event()
        self._monitor: threading.Thread | None = None
        self._update_actuals()

    # ------------------------------------------------------------ lifetime
    def start(self) -> EmulatedRobot:
        bus = self._bus or open_bus(self._bus_spec or self.config.bus, self.config.bitrate)
        self.network = canopen.Network(bus)
        self.network.NOTIFIER_CYCLE = NOTIFIER_CYCLE_S
        self.network.connect()
        for drive in self.present:
            drive.attach(self.network)
        self.network.subscribe(SYNC_COB_ID, self._on_sync)
        self._monitor = threading.Thread(target=self._watch, name="emulated-drives-heartbeat", daemon=True)
        self._monitor.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._monitor is not None:
            self._monitor.join(1.0)
        if self.network is not None:
            for drive in self.present:
                drive.detach()
            self.network.disconnect()
            self.network = None

    def __enter__(self) -> EmulatedRobot:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _watch(self) -> None:
        while not self._stop.wait(MONITOR_PERIOD_S):
            now = time.monotonic()
            for drive in self.drives:
                drive.check_consumer(now)

    # ------------------------------------------------------------ the physics
    @property
    def q(self) -> np.ndarray:
        return self.sim.q

    @property
    def v(self) -> np.ndarray:
        return self.sim.v

    def drive(self, joint: str) -> EmulatedDrive:
        return self.drives[[d.joint for d in self.config.drives].index(joint)]

    def period_s(self) -> float:
        """The drives' communication cycle period 0x1006 (the master's SYNC period), else the plant's dt."""
        raw = self.drives[0].node.data_store.get(od.COMMUNICATION_CYCLE_PERIOD, {}).get(0)
        us = int.from_bytes(raw, "little") if raw else 0
        return us * 1e-6 if us > 0 else self.default_dt

    def _on_sync(self, can_id: int, data: bytearray, timestamp: float) -> None:  # noqa: ARG002
        with self.lock:
            if self.syncs > 0:
                self._integrate(self.period_s())
            self.syncs += 1
            self._update_actuals()
        for drive in self.present:
            drive.on_sync()

    def _integrate(self, dt: float) -> None:
        """One period of PlantSimulation.step's physics (no safety layer), the drives' torques held."""
        sim = self.sim
        self.braked = not all(drive.torque_enabled for drive in self.drives)
        if self.braked:
            sim.v = np.zeros_like(sim.v)
            sim.effort = np.zeros_like(sim.v)
            sim.patient_torque = np.zeros_like(sim.v)
        else:
            tau = np.array([drive.commanded_torque() for drive in self.drives])
            ref = self.reference
            sim.patient_torque = (sim.patient.torque(*ref) if ref is not None and sim.config.patient_share > 0
                                  else np.zeros(tau.shape))
            if sim.disturbance.active_any:
                sim.patient_torque = sim.patient_torque + sim.disturbance.torque(sim.t, sim.q, sim.v)
            sim.effort = tau
            total = (tau + sim.patient_torque).tolist()
            q, v = rk4_step_floats(lambda q, v: sim.plant.acceleration_floats(q, v, total), sim.q.tolist(),
                                   sim.v.tolist(), dt)
            sim.q, sim.v = np.array(q), np.array(v)
        sim.step_index += 1

    def _update_actuals(self) -> None:
        q, v, effort = self.sim.q.tolist(), self.sim.v.tolist(), self.sim.effort.tolist()
        for j, drive in enumerate(self.drives):
            drive.set_actual(q[j], v[j], effort[j])

    def pedal_force(self) -> np.ndarray:
        """The pedal sensor's reading now (a sensor off the bus; zeros without one)."""
        m = self.sim.measure()
        return m.pedal_force
