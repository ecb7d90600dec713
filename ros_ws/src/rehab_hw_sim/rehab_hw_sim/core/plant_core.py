"""The plant above any hardware component (no rclpy): safety layer, limits,
watchdog, e-stop and reset ramp between the commander and ``write``.

ros2_control puts a hardware component behind a resource manager; here a
:class:`PlantCore` owns one :class:`~rehab_contracts.hardware_interface.
HardwareInterface` and, each period k,

1. :meth:`read` — the component fills the pre-allocated state for step k
   (once per step, however often the state is asked for);
2. :meth:`step` — the safety layer turns the commander's torque for step k
   (or None: missing, rejected) into the motors' torque or the brakes
   (saturation, limit switches, overspeed, watchdog, latched e-stop and safe
   hold, bumpless re-entry after a reset), and the component's ``write``
   applies it for the period.

So a driver gets every safety function by implementing read and write. A
component's fault (:class:`HardwareFault`, or any exception from its
methods) puts the plant in a latched emergency stop (brakes, torque off),
calls the component's ``on_error`` and is kept in :attr:`faults` with the
component's name; the plant node reports it on /diagnostics and the
safety status. A reset re-configures and re-activates a faulted component.
The plant node and the composed process's loop manager both drive this
class, so they behave alike.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from rehab_contracts.hardware_interface import (
    HardwareCommand,
    HardwareFault,
    HardwareInterface,
    HardwareState,
    Lifecycle,
)
from rehab_contracts.robot_model import RobotModel
from rehab_hw_sim.core.safety_layer import SafetyLayer, SafetyLimits, SafetyState

if TYPE_CHECKING:
    from rehab_hw_sim.core.simulation import PlantConfig


def safety_layer_for(model: RobotModel, config: PlantConfig) -> SafetyLayer:
    """The safety layer of a plant of `model` with the limits `config` gives
    (its per-joint limits, or the URDF's)."""
    effort = np.asarray(config.effort_limits or model.effort_limit, dtype=float)
    velocity = np.asarray(config.velocity_limits or model.velocity_limit, dtype=float)
    return SafetyLayer(
        SafetyLimits(effort, model.lower, model.upper, velocity, config.watchdog_s, config.hold_kp,
                     config.hold_kd, period_s=config.dt),
        gravity=model.gravity, mass_matrix=model.mass_matrix,
    )


def component_name(hardware: object) -> str:
    return str(getattr(hardware, "name", type(hardware).__name__))


class PlantCore:
    """One hardware component behind the plant's safety layer (module doc)."""

    def __init__(self, hardware: HardwareInterface, safety: SafetyLayer, period_s: float) -> None:
        if period_s <= 0:
            raise ValueError("period_s must be positive")
        self.hardware, self.safety, self.dt = hardware, safety, float(period_s)
        self.info = hardware.info
        self.state = HardwareState.for_info(self.info)
        self.command = HardwareCommand.for_info(self.info)
        self.step_index = 0
        self._read_step = -1
        self.faults: list[str] = []          # every component fault, "<component>: <what>", in order
        self.faulted = False                 # a fault since the last reset: brakes until a reset clears it

    # ------------------------------------------------------------ time and state
    @property
    def t(self) -> float:
        return self.step_index * self.dt

    @property
    def q(self) -> np.ndarray:
        """The position the safety layer holds to (module doc of HardwareState)."""
        s = self.read()
        return s.switch_position if s.switch_position is not None else s.position

    @property
    def joint_names(self) -> list[str]:
        return list(self.info.joint_names)

    # ------------------------------------------------------------ lifecycle
    def configure(self) -> None:
        self._call("configure", self.hardware.on_configure)

    def activate(self) -> None:
        self._call("activate", self.hardware.on_activate)

    def deactivate(self) -> None:
        self._call("deactivate", self.hardware.on_deactivate)

    def _call(self, what: str, fn, *args) -> bool:
        try:
            fn(*args)
            return True
        except Exception as exc:  # noqa: BLE001 - any failure of a component is a hardware fault
            self.fault(what, exc)
            return False

    def fault(self, what: str, exc: BaseException) -> None:
        """The component failed in `what`: latched e-stop, its on_error, recorded."""
        who = exc.component if isinstance(exc, HardwareFault) else component_name(self.hardware)
        text = str(exc) if isinstance(exc, HardwareFault) else f"{who}: {type(exc).__name__}: {exc}"
        # a HardwareFault names itself ("plant: non-finite state ..."); anything else is named by where it failed
        reason = f"{text} (in {what})" if isinstance(exc, HardwareFault) else f"hardware fault in {what}: {text}"
        self.faults.append(reason)
        self.safety.emergency_stop(self.t, reason, keep_torque=False)
        if not self.faulted:
            self.faulted = True
            try:
                self.hardware.on_error(reason)
            except Exception as err:  # noqa: BLE001 - on_error must not raise; if it does, say so
                self.faults.append(f"hardware fault in on_error: {who}: {err!r}")

    # ------------------------------------------------------------ the period
    def read(self) -> HardwareState:
        """The state of the current step (the component is read once per step)."""
        if self._read_step != self.step_index:
            self._read_step = self.step_index
            self._call("read", self.hardware.read, self.t, self.dt, self.state)
            self.state.step = self.step_index
        return self.state

    def step(self, command: np.ndarray | None, reference: tuple[np.ndarray, np.ndarray, np.ndarray] | None,
             fresh: bool | None = None) -> None:
        """Step k: the safety layer between `command` and the component's write."""
        s = self.read()
        q = s.switch_position if s.switch_position is not None else s.position
        tau, brakes = self.safety.apply(self.t, q, s.velocity, command, fresh)
        c = self.command
        if self.faulted:
            tau, brakes = np.zeros(self.info.n), True
        c.effort, c.brakes, c.reference = tau, brakes, reference
        self._call("write", self.hardware.write, self.t, self.dt, c)
        self.step_index += 1

    # ------------------------------------------------------------ the therapist's side
    def reset(self) -> str:
        """Clear a latched stop (safety layer's reset, bumpless); a faulted
        component is configured and activated again first (if that fails,
        the stop stays)."""
        if self.faulted:
            self.faulted = False
            if not (self._call("configure", self.hardware.on_configure)
                    and self._call("activate", self.hardware.on_activate)):
                return "nothing (the hardware is still faulted)"
        return self.safety.reset(self.t, self.q)

    @property
    def lifecycle(self) -> Lifecycle:
        return getattr(self.hardware, "lifecycle", Lifecycle.UNCONFIGURED)

    @property
    def estopped(self) -> bool:
        return self.safety.state == SafetyState.ESTOP
