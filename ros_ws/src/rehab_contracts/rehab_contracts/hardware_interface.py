"""The contract every hardware component implements (no rclpy).

Modelled on ros2_control's ``hardware_interface::SystemInterface``: a
component has a lifecycle (configure → activate → deactivate, and ``error``
from any state) and, once per control period and in the loop's one thread,
:meth:`HardwareInterface.read` fills the named *state interfaces* and
:meth:`HardwareInterface.write` sends the named *command interfaces*. The
loop and everything above it (the safety layer, the command claim, the
watchdog, the e-stop/reset ramps, the limits) exchange numbers with a
component only through :class:`HardwareState` and :class:`HardwareCommand`,
pre-allocated once and filled in place, so a real driver (a CANopen bus, a
serial link) gets all of that by implementing these few methods.

Units are SI at this boundary: rad, rad/s and N m for revolute joints,
m, m/s and N for prismatic ones, N for the force sensors; a driver converts
from and to its own units (encoder counts, per-mille of rated torque) inside.

Time: ``read(t, period)`` is called at the start of period k (t = k·period)
and returns the state the hardware measured for step k; ``write(t, period)``
is called at the end of the same period with the torque for step k, applied
until the next period. A simulated component integrates its physics over
the period inside ``write``; a real one sends the torque and lets the drives
hold it until the next SYNC.

A component reports trouble by raising :class:`HardwareFault` (from any
method); the layer above puts the robot in its safe state (``on_error``),
records the fault with its component and code, and never calls ``write``
with a motion command again until a reset.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import Protocol, runtime_checkable

import numpy as np


class JointKind(str, Enum):
    REVOLUTE = "revolute"
    PRISMATIC = "prismatic"


class Lifecycle(str, Enum):
    """ros2_control's hardware lifecycle states."""

    UNCONFIGURED = "unconfigured"
    INACTIVE = "inactive"       # configured: state readable, no torque
    ACTIVE = "active"           # torque commands accepted
    FINALIZED = "finalized"
    ERROR = "error"             # after a fault: safe state, torque off or held


class HardwareFault(Exception):
    """A fault of the hardware itself (a drive's EMCY, a lost heartbeat, a
    missing process-data frame, a non-finite simulated state, bus-off).

    ``component`` names who raised it ("plant", "canopen joint 2"), ``code``
    the device's own error code where it has one (CiA 402 0x603F), and the
    message says what happened in words a therapist's engineer can act on."""

    def __init__(self, component: str, message: str, code: int | None = None) -> None:
        self.component, self.code, self.message = component, code, message
        text = f"{component}: {message}" + (f" (error code 0x{code:04X})" if code is not None else "")
        super().__init__(text)


@dataclass(frozen=True)
class HardwareInfo:
    """What a component exposes: its joints (in command order), their kinds,
    and its force sensors (each a 3-vector state interface, world axes)."""

    joint_names: tuple[str, ...]
    joint_kinds: tuple[JointKind, ...]
    force_sensors: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if len(self.joint_kinds) != len(self.joint_names):
            raise ValueError("one joint kind per joint name")
        if len(set(self.joint_names)) != len(self.joint_names):
            raise ValueError(f"joint names must be unique: {list(self.joint_names)}")

    @property
    def n(self) -> int:
        return len(self.joint_names)


@dataclass
class HardwareState:
    """The state interfaces, filled in place by ``read`` each period."""

    position: np.ndarray                  # [rad | m]
    velocity: np.ndarray                  # [rad/s | m/s]
    effort: np.ndarray                    # torque/force the actuators applied over the last period [N m | N]
    forces: dict[str, np.ndarray] = field(default_factory=dict)   # sensor name -> force [N], world axes
    brakes: bool = False                  # the brakes hold the joints (torque off)
    step: int = 0                         # the period this state belongs to
    # Where the limit switches and the safe hold act, when that is not
    # ``position``: a simulated plant's true position (its encoder reads it
    # quantised). None = ``position`` (real hardware: the switches are
    # physical, the hold closes on the encoder).
    switch_position: np.ndarray | None = None
    # A simulation's ground truth of the patient's own torque [N m | N]
    # (/rehab/patient/effort); None on real hardware (the patient is real).
    patient_effort: np.ndarray | None = None

    @classmethod
    def for_info(cls, info: HardwareInfo) -> HardwareState:
        n = info.n
        return cls(np.zeros(n), np.zeros(n), np.zeros(n), {s: np.zeros(3) for s in info.force_sensors})


@dataclass
class HardwareCommand:
    """The command interfaces, written by the layer above before ``write``."""

    effort: np.ndarray                    # torque/force for this period [N m | N], already limited
    brakes: bool = False                  # engage the brakes, torque off (emergency stop)
    # A simulated patient follows the therapy's reference (qd, qd_dot, qd_ddot);
    # real hardware ignores it (the patient is real).
    reference: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    @classmethod
    def for_info(cls, info: HardwareInfo) -> HardwareCommand:
        return cls(np.zeros(info.n))


@runtime_checkable
class HardwareInterface(Protocol):
    """A hardware component: lifecycle plus read/write (see module doc)."""

    info: HardwareInfo
    lifecycle: Lifecycle

    def on_configure(self) -> None:
        """Open the device, check it is the one described (object
        dictionary, PDO mapping, joint count); no torque. UNCONFIGURED → INACTIVE."""

    def on_activate(self) -> None:
        """Enable the actuators (a drive's power state machine to operation
        enabled) holding zero torque. INACTIVE → ACTIVE."""

    def on_deactivate(self) -> None:
        """Torque off in a controlled way (quick stop / disable). ACTIVE → INACTIVE."""

    def on_error(self, reason: str) -> None:
        """The safe state now, from any state: quick stop / brakes, torque
        off. Must not raise. → ERROR."""

    def read(self, t: float, period: float, state: HardwareState) -> None:
        """Fill ``state`` with the measurements of this period."""

    def write(self, t: float, period: float, command: HardwareCommand) -> None:
        """Apply ``command`` for this period."""
