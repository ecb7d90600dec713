"""The CANopen (CiA 402) hardware component: one servo drive per joint.

(Over 400 lines: the lifecycle, the period's read/write and every fault
path of one component, which must be read together; units, the object
dictionary check, the PDO layout and the error codes are modules of their own.)

Lifecycle (rehab_contracts.hardware_interface):

- ``on_configure``: open the bus, per drive: the EDS checked for the PDO
  layout (:mod:`~rehab_hw_canopen.od_check`), NMT pre-operational, the
  device type read (a drive that does not answer is named), any torque
  switched off (a drive found enabled is shut down), the mode chosen
  (cyclic synchronous torque 10, profile torque 4 when 0x6502 says CST is
  unsupported), the communication cycle period 0x1006 = the loop period,
  the heartbeats (0x1017 producer; 0x1016 consumer of the master, so a
  dead master is the drive's fault), the quick stop option (stay in quick
  stop), the torque limit 0x6072 in per mille, the rated torque 0x6076
  checked against the YAML, the PDOs mapped and read back; then NMT start.
  The master produces its own heartbeat from here on.
- ``on_activate``: every drive's power state machine to OPERATION_ENABLED
  (fault reset, shutdown, switch on, enable operation) at zero torque.
- ``read``: SYNC, then wait (``tpdo_timeout_s``, default one period) for
  every drive's TPDOs of that SYNC; faults seen since the last period are
  raised here: an EMCY, a drive out of OPERATION_ENABLED, a drive's
  heartbeat older than its timeout, a missing TPDO, a bus error.
- ``write``: RPDO per drive: controlword (enable operation, or quick stop
  while the brakes are commanded) and target torque in per mille.
- ``on_deactivate`` / ``on_error``: quick stop on every drive at once (one
  RPDO each, acted on at reception), then the state confirmed by SDO.

Every fault is a :class:`HardwareFault` naming the joint, the node id and
the drive's error code (EMCY / 0x603F) where it has one; every fault path
quick-stops every drive before it returns or raises.
"""
from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Mapping
from typing import Any

import can
import canopen
from canopen.sdo import SdoAbortedError, SdoCommunicationError

from rehab_contracts.hardware_interface import (
    HardwareCommand,
    HardwareFault,
    HardwareInfo,
    HardwareState,
    JointKind,
    Lifecycle,
)
from rehab_contracts.robot_model import RobotModel
from rehab_hw_canopen import cia402 as od
from rehab_hw_canopen.bus import NOTIFIER_CYCLE_S, open_bus
from rehab_hw_canopen.cia402 import Command, Mode, State, decode_state, next_command_to_enable
from rehab_hw_canopen.config import CanopenConfig, ConfigError, DriveConfig, parse_config
from rehab_hw_canopen.error_codes import error_name
from rehab_hw_canopen.od_check import check_od, load_od
from rehab_hw_canopen.pdo_layout import LAYOUT, PDO_NOT_VALID, RPDO1, TPDO1, TPDO2, PdoSpec, describe_entry
from rehab_hw_canopen.units import AxisScaling

log = logging.getLogger(__name__)

NMT_START, NMT_PRE_OPERATIONAL = 0x01, 0x80
NMT_OPERATIONAL_STATE = 0x05
_TPDO1_STRUCT, _TPDO2_STRUCT, _RPDO1_STRUCT = TPDO1.struct, TPDO2.struct, RPDO1.struct


class _Axis:
    """The master's view of one drive (filled by the notifier thread)."""

    def __init__(self, drive: DriveConfig, node: canopen.RemoteNode) -> None:
        self.drive, self.node = drive, node
        self.scaling: AxisScaling | None = None
        self.limit_per_mille = 0
        self.mode = Mode.CYCLIC_SYNC_TORQUE
        self.statusword = 0
        self.position = 0
        self.velocity = 0
        self.torque = 0
        self.got1 = self.got2 = False
        self.last_heartbeat: float | None = None
        self.heartbeat_state: int | None = None
        self.controlword = int(Command.SHUTDOWN)

    @property
    def name(self) -> str:
        return f"joint {self.drive.joint} (node {self.drive.node_id})"


class CanopenHardware:
    """CiA 402 drives over CAN behind the hardware contract."""

    name = "canopen"

    def __init__(self, model: RobotModel, config: CanopenConfig, period_s: float, bus: can.BusABC | None = None) -> None:
        if not (math.isfinite(period_s) and period_s > 0):
            raise ValueError(f"period_s must be > 0, got {period_s}")
        self.model, self.config, self.period_s = model, config, float(period_s)
        self.info = HardwareInfo(tuple(model.joint_names), tuple(
            JointKind.PRISMATIC if config.drive_for(j).prismatic else JointKind.REVOLUTE for j in model.joint_names))
        self.lifecycle = Lifecycle.UNCONFIGURED
        self._external_bus = bus
        self.network: canopen.Network | None = None
        self.axes: list[_Axis] = []
        self._heartbeat_task: Any = None
        self._cond = threading.Condition()
        self._tx_lock = threading.RLock()           # a quick stop is never overtaken by a period's RPDOs
        self._pending: list[HardwareFault] = []      # faults seen by the notifier thread
        self._braking = False
        self._sync_count = 0
        self.tpdo_timeout_s = config.tpdo_timeout_s or self.period_s
        self.quick_stops: list[tuple[float, str]] = []   # (monotonic time, reason) of every quick stop sent
        self.faults: list[HardwareFault] = []

    @classmethod
    def from_config(cls, model: RobotModel, config: Mapping[str, Any], period_s: float) -> CanopenHardware:
        """`config`: the drives' YAML (see :mod:`rehab_hw_canopen.config`);
        a ``bus`` key there (or the plant's ``--can``) names the bus."""
        try:
            parsed = parse_config(config, model.joint_names)
        except ConfigError as exc:
            raise ValueError(f"canopen hardware_config: {exc}") from exc
        return cls(model, parsed, period_s)

    # ================================================================ faults
    def _fault(self, axis: _Axis | None, message: str, code: int | None = None) -> HardwareFault:
        f = HardwareFault(f"canopen {axis.name}" if axis else "canopen bus", message, code)
        self.faults.append(f)
        return f

    def _post(self, fault: HardwareFault) -> None:
        """A fault seen by the notifier thread: quick stop now, raised at the next read/write."""
        with self._tx_lock:
            with self._cond:
                self._pending.append(fault)
                self._cond.notify_all()
            if self.lifecycle == Lifecycle.ACTIVE:
                self._send_quick_stop(str(fault))

    @property
    def _reporting(self) -> bool:
        """Faults are raised (not yet handed to on_error)."""
        return self.lifecycle in (Lifecycle.INACTIVE, Lifecycle.ACTIVE)

    def _raise_pending(self) -> None:
        if self._pending and self._reporting:
            raise self._pending[0]

    # ================================================================ bus I/O
    def _send(self, cob_id: int, data: bytes) -> None:
        assert self.network is not None
        try:
            self.network.send_message(cob_id, data)
        except (can.CanError, OSError, RuntimeError) as exc:
            raise self._fault(None, f"send error on the bus (bus-off or no bus): {exc}") from exc

    def _sdo_read(self, axis: _Axis, index: int, sub: int = 0) -> int:
        try:
            return axis.node.sdo[index].raw if sub == 0 and not _is_record(axis.node, index) \
                else axis.node.sdo[index][sub].raw
        except SdoCommunicationError as exc:
            raise self._fault(axis, f"no answer to an SDO read of 0x{index:04X}:{sub:02X} within "
                              f"{self.config.sdo_timeout_s:g} s - is the drive powered, on this bus, with node id "
                              f"{axis.drive.node_id} and the bus's bitrate? ({exc})") from exc
        except SdoAbortedError as exc:
            raise self._fault(axis, f"the drive refused reading 0x{index:04X}:{sub:02X}: {exc}") from exc

    def _sdo_write(self, axis: _Axis, index: int, value: int, sub: int = 0) -> None:
        try:
            var = axis.node.sdo[index] if sub == 0 and not _is_record(axis.node, index) else axis.node.sdo[index][sub]
            var.raw = value
        except SdoCommunicationError as exc:
            raise self._fault(axis, f"no answer to an SDO write of 0x{index:04X}:{sub:02X} within "
                              f"{self.config.sdo_timeout_s:g} s ({exc})") from exc
        except SdoAbortedError as exc:
            raise self._fault(axis, f"the drive refused 0x{index:04X}:{sub:02X} = {value:#x}: {exc}") from exc

    # ================================================================ callbacks (notifier thread)
    def _on_tpdo1(self, axis: _Axis, data: bytearray) -> None:
        if len(data) != TPDO1.struct.size:
            self._post(self._fault(axis, f"TPDO1 of {len(data)} bytes, the mapping gives {TPDO1.struct.size}"))
            return
        sw, tq, pos = _TPDO1_STRUCT.unpack(data)
        with self._cond:
            axis.statusword, axis.torque, axis.position, axis.got1 = sw, tq, pos, True
            if axis.got2:
                self._cond.notify_all()

    def _on_tpdo2(self, axis: _Axis, data: bytearray) -> None:
        if len(data) != TPDO2.struct.size:
            self._post(self._fault(axis, f"TPDO2 of {len(data)} bytes, the mapping gives {TPDO2.struct.size}"))
            return
        (vel,) = _TPDO2_STRUCT.unpack(data)
        with self._cond:
            axis.velocity, axis.got2 = vel, True
            if axis.got1:
                self._cond.notify_all()

    def _on_emcy(self, axis: _Axis, data: bytearray) -> None:
        if len(data) < 3:
            return
        code = int.from_bytes(data[0:2], "little")
        if code == 0:                        # "error reset / no error"
            return
        self._post(self._fault(axis, f"emergency {error_name(code)} (error register 0x{data[2]:02X})", code))

    def _on_heartbeat(self, axis: _Axis, data: bytearray) -> None:
        if not data:
            return
        state = data[0] & 0x7F
        axis.last_heartbeat, previous = time.monotonic(), axis.heartbeat_state
        axis.heartbeat_state = state
        if state == 0 and previous is not None and self.lifecycle in (Lifecycle.INACTIVE, Lifecycle.ACTIVE):
            self._post(self._fault(axis, "the drive rebooted (boot-up message) during the session"))

    # ================================================================ lifecycle
    def on_configure(self) -> None:
        if self.lifecycle not in (Lifecycle.UNCONFIGURED, Lifecycle.ERROR, Lifecycle.INACTIVE):
            raise HardwareFault(self.name, f"cannot configure from {self.lifecycle.value}")
        self._close()
        self._pending.clear()
        problems = []
        dictionaries = {}
        for d in self.config.drives:
            try:
                dictionaries[d.joint] = load_od(d.eds, d.node_id)
            except ValueError as exc:
                problems.append(f"joint {d.joint}: {exc}")
                continue
            lacks = check_od(dictionaries[d.joint])
            if lacks:
                problems.append(f"joint {d.joint} (node {d.node_id}) EDS {d.eds.name}: " + "; ".join(lacks))
        if problems:
            raise HardwareFault(self.name, "PDO layout not supported by the drive type: " + " | ".join(problems))
        try:
            bus = self._external_bus or open_bus(self.config.bus, self.config.bitrate)
        except ValueError as exc:
            raise HardwareFault(self.name, str(exc)) from exc
        self.network = canopen.Network(bus)
        self.network.NOTIFIER_CYCLE = NOTIFIER_CYCLE_S
        self.network.connect()
        self.axes = []
        try:
            for d in self.config.drives:
                node = canopen.RemoteNode(d.node_id, dictionaries[d.joint])
                self.network.add_node(node)
                node.sdo.RESPONSE_TIMEOUT = self.config.sdo_timeout_s
                node.sdo.MAX_RETRIES = 1            # (canopen counts the first try as one)
                axis = _Axis(d, node)
                self.axes.append(axis)
                self.network.subscribe(0x700 + d.node_id, lambda _i, data, _t, a=axis: self._on_heartbeat(a, data))
                self.network.subscribe(0x80 + d.node_id, lambda _i, data, _t, a=axis: self._on_emcy(a, data))
                self.network.subscribe(TPDO1.cob_id(d.node_id), lambda _i, data, _t, a=axis: self._on_tpdo1(a, data))
                self.network.subscribe(TPDO2.cob_id(d.node_id), lambda _i, data, _t, a=axis: self._on_tpdo2(a, data))
            for axis in self.axes:
                self._configure_axis(axis)
            self._start_master_heartbeat()
            for axis in self.axes:
                self._send(0, bytes([NMT_START, axis.drive.node_id]))
        except HardwareFault:
            self._close()
            self.lifecycle = Lifecycle.ERROR
            raise
        self.lifecycle = Lifecycle.INACTIVE

    def _configure_axis(self, axis: _Axis) -> None:
        d, cfg = axis.drive, self.config
        self._send(0, bytes([NMT_PRE_OPERATIONAL, d.node_id]))
        device_type = self._sdo_read(axis, od.DEVICE_TYPE)
        if device_type & 0xFFFF != od.PROFILE_402:
            raise self._fault(axis, f"device type 0x{device_type:08X} is not a CiA 402 drive (profile 0x0192)")
        # no torque while configuring: a drive found enabled (a restarted master) is shut down first
        state = decode_state(self._sdo_read(axis, od.STATUSWORD))
        if state == State.QUICK_STOP_ACTIVE:
            self._sdo_write(axis, od.CONTROLWORD, Command.DISABLE_VOLTAGE)      # transition 12
        elif state in (State.OPERATION_ENABLED, State.SWITCHED_ON):
            self._sdo_write(axis, od.CONTROLWORD, Command.SHUTDOWN)             # transitions 8, 6
        axis.controlword = int(Command.SHUTDOWN)
        supported = self._sdo_read(axis, od.SUPPORTED_DRIVE_MODES)
        for mode in (Mode.CYCLIC_SYNC_TORQUE, Mode.PROFILE_TORQUE):
            if supported >> mode.supported_bit & 1:
                axis.mode = mode
                break
        else:
            raise self._fault(axis, f"supports neither cyclic synchronous torque nor profile torque "
                              f"(0x6502 = 0x{supported:08X})")
        if axis.mode != Mode.CYCLIC_SYNC_TORQUE:
            log.warning("%s: no cyclic synchronous torque (0x6502 = 0x%08X): profile torque", axis.name, supported)
        self._sdo_write(axis, od.MODES_OF_OPERATION, int(axis.mode))
        rated = self._sdo_read(axis, od.MOTOR_RATED_TORQUE)
        if d.rated_torque_mnm is not None and abs(rated - d.rated_torque_mnm) > 0.5:
            raise self._fault(axis, f"rated torque 0x6076 is {rated} mN m on the drive, {d.rated_torque_mnm:g} "
                              "mN m in the YAML: which motor is this?")
        if rated <= 0:
            raise self._fault(axis, "rated torque 0x6076 is 0: set it on the drive or give rated_torque_mnm")
        axis.scaling = d.scaling(rated)
        j = list(self.model.joint_names).index(d.joint)
        limit = d.torque_limit_nm if d.torque_limit_nm is not None else float(self.model.effort_limit[j])
        axis.limit_per_mille = axis.scaling.limit_per_mille(limit)
        self._sdo_write(axis, od.MAX_TORQUE, axis.limit_per_mille)
        self._sdo_write(axis, od.QUICK_STOP_OPTION_CODE, od.QUICK_STOP_STAY)
        self._sdo_write(axis, od.COMMUNICATION_CYCLE_PERIOD, round(self.period_s * 1e6))
        hb = cfg.heartbeat
        self._sdo_write(axis, od.PRODUCER_HEARTBEAT_TIME, hb.drive_period_ms)
        self._sdo_write(axis, od.CONSUMER_HEARTBEAT_TIME, (cfg.master_node_id << 16) | hb.drive_timeout_ms, sub=1)
        for pdo in LAYOUT:
            self._map_pdo(axis, pdo)

    def _map_pdo(self, axis: _Axis, pdo: PdoSpec) -> None:
        """CiA 301's PDO mapping procedure (invalidate, clear, map, count, validate), then read back."""
        cob = pdo.cob_id(axis.drive.node_id)
        comm, mapping = pdo.communication_index, pdo.mapping_index
        self._sdo_write(axis, comm, cob | PDO_NOT_VALID, sub=1)
        self._sdo_write(axis, comm, pdo.transmission, sub=2)
        self._sdo_write(axis, mapping, 0, sub=0)
        for k, entry in enumerate(pdo.entries(), 1):
            self._sdo_write(axis, mapping, entry, sub=k)
        self._sdo_write(axis, mapping, len(pdo.objects), sub=0)
        self._sdo_write(axis, comm, cob, sub=1)
        kind = "RPDO" if pdo.receive else "TPDO"
        got = [self._sdo_read(axis, mapping, k) for k in range(1, self._sdo_read(axis, mapping, 0) + 1)]
        if got != pdo.entries():
            raise self._fault(axis, f"{kind}{pdo.number} mapping mismatch: the drive keeps "
                              f"[{', '.join(describe_entry(e) for e in got)}], the driver needs "
                              f"[{', '.join(describe_entry(e) for e in pdo.entries())}]")
        if self._sdo_read(axis, comm, 1) & 0x7FF != cob:
            raise self._fault(axis, f"{kind}{pdo.number} COB-ID is not 0x{cob:03X} after writing it")

    def _start_master_heartbeat(self) -> None:
        assert self.network is not None
        msg = can.Message(arbitration_id=0x700 + self.config.master_node_id, data=[NMT_OPERATIONAL_STATE],
                          is_extended_id=False)
        try:
            self._heartbeat_task = self.network.bus.send_periodic(msg, self.config.heartbeat.master_period_ms / 1000)
        except (can.CanError, OSError) as exc:
            raise self._fault(None, f"cannot start the master's heartbeat: {exc}") from exc

    def on_activate(self) -> None:
        if self.lifecycle != Lifecycle.INACTIVE:
            raise HardwareFault(self.name, f"cannot activate from {self.lifecycle.value}")
        self._raise_pending()
        try:
            for axis in self.axes:
                self._send_rpdo(axis, int(Command.SHUTDOWN), 0)
            for axis in self.axes:
                self._enable(axis)
        except HardwareFault:
            self._send_quick_stop("activation failed")
            self.lifecycle = Lifecycle.ERROR
            raise
        self._braking = False
        self.lifecycle = Lifecycle.ACTIVE

    def _enable(self, axis: _Axis) -> None:
        """Walk the power state machine to OPERATION_ENABLED (by SDO, each step confirmed)."""
        deadline = time.monotonic() + self.config.enable_timeout_s
        resets = 0
        while True:
            sw = self._sdo_read(axis, od.STATUSWORD)
            state = decode_state(sw)
            if state == State.OPERATION_ENABLED:
                axis.controlword = int(Command.ENABLE_OPERATION)
                return
            if time.monotonic() > deadline:
                code = self._sdo_read(axis, od.ERROR_CODE) if state == State.FAULT else None
                why = f"still in {state.value if state else f'statusword 0x{sw:04X}'}"
                if state == State.FAULT and resets:
                    why = "the fault does not reset: " + error_name(code or 0)
                raise self._fault(axis, f"cannot enable operation within {self.config.enable_timeout_s:g} s: "
                                  f"{why}", code)
            command = next_command_to_enable(state) if state is not None else None
            if command == Command.FAULT_RESET:
                resets += 1
                self._sdo_write(axis, od.CONTROLWORD, 0)              # the reset acts on a rising edge
            if command is not None:
                self._sdo_write(axis, od.CONTROLWORD, int(command))
                axis.controlword = int(command) if command != Command.FAULT_RESET else 0
            if command in (None, Command.FAULT_RESET):
                time.sleep(0.01)

    def on_deactivate(self) -> None:
        """Quick stop (the drives brake the motion), then voltage off (transition 12)."""
        self._send_quick_stop("deactivate")
        for axis in self.axes:
            try:
                self._sdo_write(axis, od.CONTROLWORD, Command.DISABLE_VOLTAGE)
                axis.controlword = int(Command.DISABLE_VOLTAGE)
            except HardwareFault as exc:
                log.warning("deactivate: %s", exc)
        self.lifecycle = Lifecycle.INACTIVE

    def on_error(self, reason: str) -> None:
        """Quick stop on every drive now (never raises); the bus and the
        master's heartbeat stay up so the drives stay stopped and a reset
        can re-configure."""
        try:
            self._send_quick_stop(reason)
        except Exception as exc:  # noqa: BLE001 - the safe state must not raise
            log.error("quick stop on error failed: %s", exc)
        self.lifecycle = Lifecycle.ERROR
        with self._cond:
            self._pending.clear()             # handed over; read goes on giving the state

    def shutdown(self) -> None:
        """Quick stop, then close the bus (the end of a session)."""
        if self.network is not None:
            self._send_quick_stop("shutdown")
        self._close()
        self.lifecycle = Lifecycle.FINALIZED

    def _close(self) -> None:
        if self._heartbeat_task is not None:
            try:
                self._heartbeat_task.stop()
            except Exception:  # noqa: BLE001
                pass
            self._heartbeat_task = None
        if self.network is not None:
            net, self.network = self.network, None
            try:
                if self._external_bus is not None:
                    if net.notifier is not None:
                        net.notifier.stop(1.0)
                else:
                    net.disconnect()
            except Exception as exc:  # noqa: BLE001
                log.warning("closing the bus: %s", exc)

    def _send_quick_stop(self, reason: str) -> None:
        """QUICK STOP on every drive (one RPDO each, acted on at reception)."""
        with self._tx_lock:
            self._braking = True
            self.quick_stops.append((time.monotonic(), reason))
            if self.network is None:
                return
            for axis in self.axes:
                axis.controlword = int(Command.QUICK_STOP)
                try:
                    self._send_rpdo(axis, int(Command.QUICK_STOP), 0)
                except HardwareFault as exc:
                    log.error("%s: quick stop not sent: %s", axis.name, exc)

    def _send_rpdo(self, axis: _Axis, controlword: int, torque: int) -> None:
        self._send(RPDO1.cob_id(axis.drive.node_id), _RPDO1_STRUCT.pack(controlword, torque))

    def drive_states(self) -> list[State | None]:
        """Every drive's power state, read now by SDO (diagnostics, tests)."""
        return [decode_state(self._sdo_read(a, od.STATUSWORD)) for a in self.axes]

    # ================================================================ the period
    def read(self, t: float, period: float, state: HardwareState) -> None:  # noqa: ARG002
        if self.network is None:
            raise HardwareFault(self.name, "read before configure")
        self._raise_pending()
        reporting = self._reporting
        if reporting:
            self._check_bus()
            self._check_heartbeats()
        with self._cond:
            for axis in self.axes:
                axis.got1 = axis.got2 = False
        self._send(0x80, b"")
        self._sync_count += 1
        deadline = time.monotonic() + self.tpdo_timeout_s
        with self._cond:
            while not all(a.got1 and a.got2 for a in self.axes) and not self._pending:
                left = deadline - time.monotonic()
                if left <= 0:
                    break
                self._cond.wait(left)
            missing = [a for a in self.axes if not (a.got1 and a.got2)]
        self._raise_pending()
        if missing and not reporting:
            missing = []                      # after a fault: the last state stands
            for axis in self.axes:
                axis.got1 = axis.got2 = True
        if missing:
            fault = self._fault(missing[0], "no TPDO within {:.1f} ms of SYNC {} (missing from: {})".format(
                self.tpdo_timeout_s * 1e3, self._sync_count, ", ".join(a.name for a in missing)))
            self._send_quick_stop(str(fault))
            raise fault
        for j, axis in enumerate(self.axes):
            s = axis.scaling
            state.position[j] = s.position(axis.position)
            state.velocity[j] = s.velocity(axis.velocity)
            state.effort[j] = s.effort(axis.torque)
        state.brakes = self._braking
        if self.lifecycle == Lifecycle.ACTIVE:
            expected = State.QUICK_STOP_ACTIVE if self._braking else State.OPERATION_ENABLED
            for axis in self.axes:
                now = decode_state(axis.statusword)
                if now != expected and not (self._braking and now == State.OPERATION_ENABLED):
                    self._drive_left(axis, now)

    def _drive_left(self, axis: _Axis, now: State | None) -> None:
        code = None
        if now in (State.FAULT, State.FAULT_REACTION_ACTIVE):
            try:
                code = self._sdo_read(axis, od.ERROR_CODE)
            except HardwareFault:
                code = None
        self._send_quick_stop(f"{axis.name} left operation enabled")
        what = now.value if now else f"statusword 0x{axis.statusword:04X}"
        raise self._fault(axis, f"the drive left operation enabled: now {what}"
                          + (f", {error_name(code)}" if code else ""), code)

    def _check_bus(self) -> None:
        assert self.network is not None
        notifier = self.network.notifier
        exc = notifier.exception if notifier is not None else None
        if exc is not None:
            fault = self._fault(None, f"the bus stopped receiving (bus-off or device gone): {exc}")
            self._send_quick_stop(str(fault))
            raise fault
        state = getattr(self.network.bus, "state", None)
        if state == can.BusState.ERROR:
            fault = self._fault(None, "the bus is in error state (bus-off)")
            self._send_quick_stop(str(fault))
            raise fault

    def _check_heartbeats(self) -> None:
        timeout = self.config.heartbeat.master_timeout_ms / 1000.0
        now = time.monotonic()
        for axis in self.axes:
            last = axis.last_heartbeat
            if last is None or now - last > timeout:
                age = "never" if last is None else f"{(now - last) * 1e3:.0f} ms ago"
                fault = self._fault(axis, f"heartbeat lost: last heard {age} (timeout {timeout * 1e3:.0f} ms)",
                                    0x8130)
                self._send_quick_stop(str(fault))
                raise fault

    def write(self, t: float, period: float, command: HardwareCommand) -> None:  # noqa: ARG002
        if self.network is None:
            raise HardwareFault(self.name, "write before configure")
        with self._tx_lock:
            self._raise_pending()
            if self.lifecycle != Lifecycle.ACTIVE:
                return
            brakes = bool(command.brakes)
            if brakes:
                if not self._braking:
                    self._send_quick_stop("brakes commanded")
                return
            self._braking = False              # (after brakes) transition 16: quick stop active -> enabled
            cw = int(Command.ENABLE_OPERATION)
            effort = command.effort.tolist()
            for j, axis in enumerate(self.axes):
                axis.controlword = cw
                self._send_rpdo(axis, cw, axis.scaling.torque_per_mille(effort[j], axis.limit_per_mille))


def _is_record(node: canopen.RemoteNode, index: int) -> bool:
    from canopen.objectdictionary import ODVariable

    return not isinstance(node.object_dictionary[index], ODVariable)

