"""A test rig: the zhang2011 leg's emulated drives and the CANopen component
on a virtual bus of their own (in-process), and condition waits."""
from __future__ import annotations

import copy
import itertools
import time
from collections.abc import Callable
from typing import Any

import yaml

from rehab_contracts.hardware_interface import HardwareCommand, HardwareState
from rehab_contracts.robot_model import RobotModel
from rehab_hw_canopen.config import CONFIG_DIR, parse_config
from rehab_hw_canopen.driver import CanopenHardware
from rehab_hw_canopen.emulator.drive import DriveOptions
from rehab_hw_canopen.emulator.robot import EmulatedRobot
from rehab_hw_sim.core.robots import resolve_robot_urdf
from rehab_hw_sim.core.simulation import PlantConfig

PERIOD_S = 0.002
#: generous: a shared 2-core CI machine may pause a thread for a long time
TIMEOUT_S = 10.0
_channels = itertools.count()
MODEL = RobotModel.from_urdf_string(resolve_robot_urdf("zhang2011_leg").read_text())
START = (0.4894678648443908, -0.991974178964503)


def wait_until(condition: Callable[[], bool], timeout_s: float = TIMEOUT_S, what: str = "condition") -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
        time.sleep(0.002)


def drives_yaml(**changes: Any) -> dict[str, Any]:
    """The shipped zhang2011 drives YAML on a fresh virtual channel, lockstep-generous timeouts."""
    raw = yaml.safe_load((CONFIG_DIR / "zhang2011_leg.yaml").read_text())
    raw["bus"] = f"virtual:test-canopen-{next(_channels)}"
    raw["tpdo_timeout_s"] = TIMEOUT_S
    raw["sdo_timeout_s"] = 1.0
    raw["heartbeat"] = {"master_period_ms": 10, "drive_period_ms": 10, "drive_timeout_ms": 3000,
                        "master_timeout_ms": 3000}
    for key, value in changes.items():
        raw[key] = value
    return raw


class Rig:
    """Emulated drives + the component; `emulated` may describe the drives
    differently from what the master is told (`master`)."""

    def __init__(self, master: dict[str, Any] | None = None, emulated: dict[str, Any] | None = None,
                 options: dict[str, DriveOptions] | None = None, omit: tuple[str, ...] = (),
                 plant: PlantConfig | None = None) -> None:
        self.master = master or drives_yaml()
        emu_raw = copy.deepcopy(emulated) if emulated is not None else copy.deepcopy(self.master)
        emu_raw["bus"] = self.master["bus"]
        self.robot = EmulatedRobot(MODEL, plant or PlantConfig(dt=PERIOD_S, initial_positions=START, pedal_frame=""),
                                   parse_config(emu_raw, MODEL.joint_names), options=options, omit=omit).start()
        self.hw = CanopenHardware.from_config(MODEL, self.master, PERIOD_S)
        self.state = HardwareState.for_info(self.hw.info)
        self.command = HardwareCommand.for_info(self.hw.info)
        self.k = 0

    def up(self) -> Rig:
        self.hw.on_configure()
        self.hw.on_activate()
        return self

    def period(self, effort: tuple[float, ...] | None = None, brakes: bool = False) -> HardwareState:
        """One period: read, then write `effort` (default: the nominal model's gravity torque)."""
        t = self.k * PERIOD_S
        self.hw.read(t, PERIOD_S, self.state)
        self.command.effort[:] = effort if effort is not None else MODEL.gravity(self.state.position) * 0.8
        self.command.brakes = brakes
        self.hw.write(t, PERIOD_S, self.command)
        self.k += 1
        return self.state

    def close(self) -> None:
        try:
            self.hw.shutdown()
        finally:
            self.robot.stop()

    def __enter__(self) -> Rig:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
