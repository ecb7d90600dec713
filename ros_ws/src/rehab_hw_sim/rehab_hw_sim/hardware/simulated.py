"""The simulated robot + patient as a hardware component (no rclpy).

The physics (the "real" plant: scaled M, V, G and friction, RK4), the
patient's voluntary torque and disturbance episodes, the encoder and the
force sensors of :class:`~rehab_hw_sim.core.simulation.PlantSimulation`,
behind the read/write of :mod:`rehab_contracts.hardware_interface`. No
safety layer here: :class:`~rehab_hw_sim.core.plant_core.PlantCore` sits
above every component. ``write`` integrates the period with the torque the
safety layer let through (``PlantSimulation.integrate``), so the plant node
with this component gives the numbers PlantSimulation.step gives.
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from rehab_contracts.hardware_interface import (
    HardwareCommand,
    HardwareInfo,
    HardwareState,
    JointKind,
    Lifecycle,
)
from rehab_contracts.robot_model import RobotModel
from rehab_contracts.topics import PEDAL_SENSOR
from rehab_hw_sim.core.simulation import PlantConfig, PlantSimulation

#: the limb scenario's two sensors (akdogan2011: thigh and calf cuffs)
LIMB_SENSORS = ("thigh", "calf")


class SimulatedHardware:
    """PlantSimulation's physics, patient and sensors as a component."""

    name = "sim"

    def __init__(self, sim: PlantSimulation, pedal_sensor: str = PEDAL_SENSOR, limb: Any = None) -> None:
        self.sim, self.limb = sim, limb
        self.pedal_sensor = pedal_sensor if sim.pedal is not None else None
        sensors = ((self.pedal_sensor,) if self.pedal_sensor else ()) + (LIMB_SENSORS if limb is not None else ())
        self.info = HardwareInfo(tuple(sim.model.joint_names), tuple(JointKind.REVOLUTE for _ in sim.model.joint_names),
                                 sensors)
        self.lifecycle = Lifecycle.UNCONFIGURED
        self._brakes = False

    @classmethod
    def from_config(cls, model: RobotModel, config: Mapping[str, Any], period_s: float) -> SimulatedHardware:
        """`config`: the plant node's parameters (PlantConfig's names, and
        ``wrench_sensor``, ``limb_scenario``)."""
        p = dict(config)
        sim = PlantSimulation(model, PlantConfig.from_params(p, model.nq, period_s))
        limb = None
        if p.get("limb_scenario"):
            from rehab_hw_sim.core.limb_interaction import LimbInteraction, attach

            limb = attach(sim, LimbInteraction.from_file(model, p["limb_scenario"]))
        return cls(sim, str(p.get("wrench_sensor", PEDAL_SENSOR)), limb)

    # ------------------------------------------------------------ lifecycle
    def on_configure(self) -> None:
        self.lifecycle = Lifecycle.INACTIVE

    def on_activate(self) -> None:
        self.lifecycle = Lifecycle.ACTIVE

    def on_deactivate(self) -> None:
        self.lifecycle = Lifecycle.INACTIVE

    def on_error(self, reason: str) -> None:  # noqa: ARG002 - the simulation has nothing to switch off
        self.lifecycle = Lifecycle.ERROR

    # ------------------------------------------------------------ the period
    def read(self, t: float, period: float, state: HardwareState) -> None:  # noqa: ARG002
        m = self.sim.measure()
        state.position[:] = m.q
        state.velocity[:] = m.v
        state.effort[:] = m.effort
        if self.pedal_sensor:
            state.forces[self.pedal_sensor][:] = m.pedal_force
        if self.limb is not None:
            for name in LIMB_SENSORS:
                state.forces[name][:] = self.limb.readings[name]
        state.switch_position = self.sim.q           # limit switches and hold act on the true position
        if state.patient_effort is None:
            state.patient_effort = np.zeros(self.info.n)
        state.patient_effort[:] = m.patient_torque
        state.brakes = self._brakes

    def write(self, t: float, period: float, command: HardwareCommand) -> None:  # noqa: ARG002
        self._brakes = bool(command.brakes)
        self.sim.integrate(np.array(command.effort, dtype=float), self._brakes, command.reference)

    # ------------------------------------------------------------ the sim's extras (the plant node's /rehab/tare)
    def tare(self) -> str | None:
        """Tare the force sensors; None when there is none."""
        done = []
        if self.limb is not None:
            self.limb.tare()
            done.append("thigh and calf")
        if self.sim.pedal is not None:
            self.sim.pedal.tare()
            done.append("pedal")
        return " and ".join(done) or None

    @property
    def disturbance(self):
        return self.sim.disturbance
