"""The CANopen component with its emulated drives in the same process, on a
virtual bus of their own: what ``--hardware canopen --can virtual`` runs.

Everything between the plant and the drives is the real component's
(:class:`~rehab_hw_canopen.driver.CanopenHardware`: SDO configuration, the
power state machine, SYNC, PDOs, heartbeats, faults). What a real robot has
off the bus is the emulator's: the patient follows the command's
``reference`` (as the simulated plant's does; a real component ignores it),
and the pedal's force sensor is read from the emulated plant (state
interface ``pedal``), so a session here gives the simulated plant's session
to within the drives' quantisation.
"""
from __future__ import annotations

import itertools
from collections.abc import Mapping
from typing import Any

from rehab_contracts.hardware_interface import HardwareCommand, HardwareInfo, HardwareState, Lifecycle
from rehab_contracts.robot_model import RobotModel
from rehab_contracts.topics import PEDAL_SENSOR
from rehab_hw_canopen.config import ConfigError, parse_config
from rehab_hw_canopen.driver import CanopenHardware
from rehab_hw_canopen.emulator.robot import EmulatedRobot
from rehab_hw_sim.core.simulation import PlantConfig

_channels = itertools.count()


class EmulatedCanopenHardware(CanopenHardware):
    """CanopenHardware + EmulatedRobot on a private virtual bus."""

    name = "canopen (emulated drives)"
    #: the plant node hands it its own simulated-plant settings (rehab_hw_sim.hardware.loader.driver_config)
    takes_plant_settings = True

    def __init__(self, model: RobotModel, drives: Mapping[str, Any], plant: PlantConfig, period_s: float) -> None:
        raw = dict(drives)
        raw["bus"] = f"virtual:rehab-emulated-{id(self)}-{next(_channels)}"
        try:
            config = parse_config(raw, model.joint_names)
        except ConfigError as exc:
            raise ValueError(f"canopen hardware_config: {exc}") from exc
        super().__init__(model, config, period_s)
        self.robot = EmulatedRobot(model, plant, config)
        if self.robot.sim.pedal is not None:
            self.info = HardwareInfo(self.info.joint_names, self.info.joint_kinds, (PEDAL_SENSOR,))
        self._started = False

    @classmethod
    def from_config(cls, model: RobotModel, config: Mapping[str, Any], period_s: float) -> EmulatedCanopenHardware:
        """`config`: the drives' YAML; its optional ``plant`` mapping holds the
        emulated plant's settings by the plant node's parameter names
        (PlantConfig: initial_positions, mass_scale, seed, ...)."""
        drives = {k: v for k, v in config.items() if k != "plant"}
        try:
            plant = PlantConfig.from_params(dict(config.get("plant") or {}), model.nq, period_s)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"canopen hardware_config: plant: {exc}") from exc
        return cls(model, drives, plant, period_s)

    def on_configure(self) -> None:
        if not self._started:
            self.robot.start()
            self._started = True
        super().on_configure()

    def read(self, t: float, period: float, state: HardwareState) -> None:
        super().read(t, period, state)
        if PEDAL_SENSOR in state.forces:
            state.forces[PEDAL_SENSOR][:] = self.robot.pedal_force()

    def write(self, t: float, period: float, command: HardwareCommand) -> None:
        self.robot.reference = command.reference
        super().write(t, period, command)

    def shutdown(self) -> None:
        super().shutdown()
        if self._started:
            self.robot.stop()
            self._started = False
        self.lifecycle = Lifecycle.FINALIZED
