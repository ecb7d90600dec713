"""A hardware component that is not the simulation, for the conformance
test: each joint a unit inertia with viscous friction and the model's
gravity, integrated per period (semi-implicit Euler), brakes holding the
joints. It shows what a driver writes: ``from_config``, the lifecycle,
``read`` filling the state in place, ``write`` applying the torque."""
from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from rehab_contracts.hardware_interface import (
    HardwareCommand,
    HardwareFault,
    HardwareInfo,
    HardwareState,
    JointKind,
    Lifecycle,
)
from rehab_contracts.robot_model import RobotModel


class RigidArm:
    name = "rigid arm"

    def __init__(self, model: RobotModel, friction: float, q0: np.ndarray) -> None:
        self.model, self.friction = model, friction
        self.info = HardwareInfo(tuple(model.joint_names), tuple(JointKind.REVOLUTE for _ in model.joint_names))
        self.lifecycle = Lifecycle.UNCONFIGURED
        self.q, self.v, self.tau = q0.copy(), np.zeros(model.nq), np.zeros(model.nq)
        self.brakes = False

    @classmethod
    def from_config(cls, model: RobotModel, config: Mapping[str, Any], period_s: float) -> RigidArm:  # noqa: ARG003
        q0 = np.asarray(config.get("initial_positions", [0.4894678648443908, -0.991974178964503]), dtype=float)
        return cls(model, float(config.get("friction_nm_s_rad", 5.0)), q0)

    def on_configure(self) -> None:
        self.lifecycle = Lifecycle.INACTIVE

    def on_activate(self) -> None:
        if self.lifecycle == Lifecycle.UNCONFIGURED:
            raise HardwareFault(self.name, "activated before it was configured")
        self.lifecycle = Lifecycle.ACTIVE

    def on_deactivate(self) -> None:
        self.lifecycle = Lifecycle.INACTIVE

    def on_error(self, reason: str) -> None:  # noqa: ARG002
        self.brakes = True
        self.lifecycle = Lifecycle.ERROR

    def read(self, t: float, period: float, state: HardwareState) -> None:  # noqa: ARG002
        state.position[:] = self.q
        state.velocity[:] = self.v
        state.effort[:] = self.tau
        state.brakes = self.brakes

    def write(self, t: float, period: float, command: HardwareCommand) -> None:  # noqa: ARG002
        self.brakes = bool(command.brakes)
        if self.brakes:
            self.v[:] = 0.0
            self.tau[:] = 0.0
            return
        self.tau[:] = command.effort
        a = self.tau - self.model.gravity(self.q) - self.friction * self.v
        self.v += a * period
        self.q += self.v * period
