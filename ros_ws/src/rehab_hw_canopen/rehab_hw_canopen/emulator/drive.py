"""One emulated CiA 402 servo drive: a ``canopen`` LocalNode (SDO server,
NMT slave, heartbeat producer, EMCY producer) with the drive profile's power
state machine, modes of operation, torque limit, PDOs as the master maps
them, and a heartbeat consumer (CiA 301 0x1016) whose timeout is a fault
with a quick stop as its reaction (error code 0x8130).

Its motor is not here: :class:`~rehab_hw_canopen.emulator.robot.EmulatedRobot`
owns one physics for all joints, reads each drive's torque at a SYNC and
writes back the measured position, velocity and torque.
"""
from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import canopen
from canopen.objectdictionary import ODVariable
from canopen.sdo import SdoAbortedError

from rehab_hw_canopen import cia402 as od
from rehab_hw_canopen.cia402 import Command, Mode, State
from rehab_hw_canopen.od_check import load_od
from rehab_hw_canopen.pdo_layout import PDO_NOT_VALID
from rehab_hw_canopen.units import AxisScaling

log = logging.getLogger(__name__)

#: SDO abort codes (CiA 301)
ABORT_VALUE_RANGE = 0x06090030
ABORT_CANNOT_MAP = 0x06040041
ABORT_STATE = 0x08000022          # data cannot be stored because of the device state

HEARTBEAT_ERROR = 0x8130
#: a drive with a fixed TPDO1 (accepts writes, keeps this): statusword and position only
FIXED_TPDO1 = (0x1A00, (2, 0x60410010, 0x60640020))
ERROR_REGISTER_GENERIC = 0x01
ERROR_REGISTER_COMMUNICATION = 0x10


@dataclass
class DriveOptions:
    """How an emulated drive misbehaves (tests), all off by default."""

    start_state: State = State.SWITCH_ON_DISABLED
    start_error_code: int = 0x1000            # the fault code when start_state is FAULT
    persistent_fault: bool = False            # a fault reset does not clear the fault
    fixed_tpdo_mapping: bool = False          # writes to 0x1A00 are accepted, FIXED_TPDO1 stays
    not_ready_s: float = 0.05                 # NOT_READY_TO_SWITCH_ON lasts this long


class EmulatedDrive:
    """A CiA 402 drive on a canopen LocalNode."""

    def __init__(self, node_id: int, eds: Path, scaling: AxisScaling, options: DriveOptions | None = None) -> None:
        self.options = options or DriveOptions()
        self.node = canopen.LocalNode(node_id, load_od(eds, node_id))
        self.scaling = scaling
        self.lock = threading.RLock()
        self.state = self.options.start_state
        self._born = time.monotonic()
        self.error_code = self.options.start_error_code if self.state == State.FAULT else 0
        self.controlword = 0
        self.mode = 0
        self.target_torque = 0                # per mille
        self.max_torque = int(self._default(od.MAX_TORQUE, 1000))
        self.supported_modes = int(self._default(od.SUPPORTED_DRIVE_MODES, 0))
        self.quick_stop_option = int(self._default(od.QUICK_STOP_OPTION_CODE, 2))
        self.position_counts = 0
        self.velocity_value = 0
        self.torque_actual = 0
        self.consumer: tuple[int, float] | None = None     # (producer node id, timeout s)
        self.consumer_last: float | None = None            # monotonic time of its last heartbeat
        self.emcy_sent: list[int] = []
        self.events: list[tuple[float, str]] = []          # (monotonic time, what happened)
        self._rpdo_subscriptions: list[int] = []
        self._tpdo_cache: list[tuple[int, list[tuple[ODVariable, int, int]]]] | None = None
        self.node.data_store.setdefault(od.MOTOR_RATED_TORQUE, {})[0] = \
            self.node.object_dictionary[od.MOTOR_RATED_TORQUE].encode_raw(round(scaling.rated_torque_nm * 1000))
        self.node.add_read_callback(self._on_read)
        self.node.add_write_callback(self._on_write)

    @property
    def node_id(self) -> int:
        return self.node.id

    def _default(self, index: int, fallback: int) -> int:
        var = self.node.object_dictionary[index]
        return var.default if var.default is not None else fallback

    # ------------------------------------------------------------ network
    def attach(self, network: canopen.Network) -> None:
        network.add_node(self.node)
        self.node.nmt.send_command(0x80)                   # INITIALISING -> PRE-OPERATIONAL
        network.send_message(0x700 + self.node_id, bytes([0]))   # boot-up
        network.subscribe(0, self._on_nmt)                 # after the NMT slave's own handler
        self._remap()

    def detach(self) -> None:
        self.node.nmt.stop_heartbeat()
        net = self.node.network
        net.unsubscribe(0, self._on_nmt)
        for cob in self._rpdo_subscriptions:
            net.unsubscribe(cob, self._on_rpdo)
        self._rpdo_subscriptions = []
        if self.consumer is not None:
            net.unsubscribe(0x700 + self.consumer[0], self._on_consumer_heartbeat)
        self.consumer = None

    def _on_nmt(self, can_id: int, data: bytearray, timestamp: float) -> None:  # noqa: ARG002
        """Entering OPERATIONAL: the PDOs as the master mapped them."""
        if len(data) >= 2 and data[1] in (0, self.node_id) and self.operational:
            self._remap()

    @property
    def operational(self) -> bool:
        return self.node.nmt.state == "OPERATIONAL"

    # ------------------------------------------------------------ state machine
    def _settle(self) -> None:
        if self.state == State.NOT_READY_TO_SWITCH_ON and time.monotonic() - self._born >= self.options.not_ready_s:
            self._set_state(State.SWITCH_ON_DISABLED, "self-test done")
        if self.state == State.FAULT_REACTION_ACTIVE:
            self._set_state(State.FAULT, "fault reaction done")

    def _set_state(self, state: State, why: str) -> None:
        if state != self.state:
            self.events.append((time.monotonic(), f"{self.state.value} -> {state.value} ({why})"))
            self.state = state

    def statusword(self) -> int:
        with self.lock:
            self._settle()
            sw = od.STATUSWORD_OF[self.state] | od.STATUS_REMOTE
            if self.state in (State.SWITCHED_ON, State.OPERATION_ENABLED, State.QUICK_STOP_ACTIVE,
                              State.READY_TO_SWITCH_ON):
                sw |= od.STATUS_VOLTAGE_ENABLED
            return sw

    def apply_controlword(self, cw: int) -> None:
        with self.lock:
            self._settle()
            rising_reset = bool(cw & 0x80) and not (self.controlword & 0x80)
            self.controlword = cw
            command = od.decode_command(cw)
            if command is None:
                return
            if command == Command.FAULT_RESET:
                if not rising_reset or self.state != State.FAULT:
                    return
                if self.options.persistent_fault:
                    self.events.append((time.monotonic(), "fault reset refused: the fault persists"))
                    return
                self.error_code = 0
                self._store(od.ERROR_REGISTER, 0)
                self.node.emcy.reset()
            before = self.state
            self._set_state(od.transition(self.state, command, self.quick_stop_option), f"controlword 0x{cw:04X}")
            if self.state == State.OPERATION_ENABLED and before != State.OPERATION_ENABLED:
                self.target_torque = 0 if before != State.QUICK_STOP_ACTIVE else self.target_torque

    def fault(self, code: int, why: str, register: int = ERROR_REGISTER_GENERIC) -> None:
        """A fault: the fault reaction (brake) and FAULT, an EMCY with `code`."""
        with self.lock:
            if self.state in (State.FAULT, State.FAULT_REACTION_ACTIVE):
                return
            self.error_code = code
            self._set_state(State.FAULT_REACTION_ACTIVE, why)
            self._set_state(State.FAULT, "fault reaction done")
            self.target_torque = 0
            self._store(od.ERROR_REGISTER, register)
        self.emcy_sent.append(code)
        try:
            self.node.emcy.send(code, register)
        except Exception as exc:  # noqa: BLE001 - a drive on a dead bus still faults
            log.warning("drive %d: EMCY not sent: %s", self.node_id, exc)

    @property
    def torque_enabled(self) -> bool:
        """The power stage drives the motor (otherwise its brake holds it)."""
        with self.lock:
            self._settle()
            return self.state == State.OPERATION_ENABLED and self.mode in (Mode.CYCLIC_SYNC_TORQUE,
                                                                           Mode.PROFILE_TORQUE)

    def commanded_torque(self) -> float:
        """The joint torque [N m | N] the motor applies (target torque clipped to ±max torque)."""
        with self.lock:
            lim = self.max_torque
            per_mille = max(-lim, min(lim, self.target_torque))
            return self.scaling.effort(per_mille)

    def set_actual(self, q: float, v: float, effort: float) -> None:
        s = self.scaling
        with self.lock:
            self.position_counts = s.counts(q)
            self.velocity_value = s.velocity_value(v)
            self.torque_actual = s.torque_per_mille(effort)

    # ------------------------------------------------------------ object dictionary
    def _store(self, index: int, value: int, sub: int = 0) -> None:
        var = self.node.object_dictionary[index]
        if not isinstance(var, ODVariable):
            var = var[sub]
        self.node.data_store.setdefault(index, {})[sub] = var.encode_raw(value)

    def _live(self, index: int) -> int | None:
        if index == od.STATUSWORD:
            return self.statusword()
        if index == od.POSITION_ACTUAL:
            return self.position_counts
        if index == od.VELOCITY_ACTUAL:
            return self.velocity_value
        if index == od.TORQUE_ACTUAL:
            return self.torque_actual
        if index == od.ERROR_CODE:
            return self.error_code
        if index == od.MODES_OF_OPERATION_DISPLAY:
            return self.mode
        if index == od.CONTROLWORD:
            return self.controlword
        if index == od.TARGET_TORQUE:
            return self.target_torque
        if index == od.MAX_TORQUE:
            return self.max_torque
        if index == od.MODES_OF_OPERATION:
            return self.mode
        return None

    def _on_read(self, index: int, subindex: int, **_: object) -> int | None:
        if self.options.fixed_tpdo_mapping and index == FIXED_TPDO1[0]:
            return FIXED_TPDO1[1][subindex] if subindex < len(FIXED_TPDO1[1]) else 0
        return self._live(index)

    def _on_write(self, index: int, subindex: int, od: ODVariable, data: bytes, **_: object) -> None:
        self._apply_write(index, subindex, od.decode_raw(data))

    def _apply_write(self, index: int, subindex: int, value: int) -> None:
        if index == od.CONTROLWORD:
            self.apply_controlword(value)
        elif index == od.TARGET_TORQUE:
            with self.lock:
                self.target_torque = value
        elif index == od.MAX_TORQUE:
            with self.lock:
                self.max_torque = value
        elif index == od.MODES_OF_OPERATION:
            try:
                supported = Mode(value).supported_bit
            except (ValueError, KeyError):
                raise SdoAbortedError(ABORT_VALUE_RANGE) from None
            if not self.supported_modes >> supported & 1:
                raise SdoAbortedError(ABORT_VALUE_RANGE)
            with self.lock:
                self.mode = value
        elif index == od.QUICK_STOP_OPTION_CODE:
            self.quick_stop_option = value
        elif index == od.CONSUMER_HEARTBEAT_TIME and subindex == 1:
            self._set_consumer(value)
        elif od_is_pdo(index):
            self._tpdo_cache = None
            if index < 0x1800:
                self._pending_remap = True

    # ------------------------------------------------------------ heartbeat consumer
    def _set_consumer(self, value: int) -> None:
        net = self.node.network
        if self.consumer is not None:
            net.unsubscribe(0x700 + self.consumer[0], self._on_consumer_heartbeat)
        producer, ms = (value >> 16) & 0x7F, value & 0xFFFF
        self.consumer = (producer, ms / 1000.0) if producer and ms else None
        self.consumer_last = None                          # armed by the first heartbeat (CiA 301)
        if self.consumer is not None:
            net.subscribe(0x700 + producer, self._on_consumer_heartbeat)

    def _on_consumer_heartbeat(self, can_id: int, data: bytearray, timestamp: float) -> None:  # noqa: ARG002
        self.consumer_last = time.monotonic()

    def check_consumer(self, now: float) -> None:
        """Called every millisecond by the robot: a silent master is a fault."""
        c, last = self.consumer, self.consumer_last
        if c is not None and last is not None and now - last > c[1]:
            self.consumer_last = None
            self.fault(HEARTBEAT_ERROR, f"no heartbeat from node {c[0]} for {c[1] * 1000:.0f} ms",
                       ERROR_REGISTER_GENERIC | ERROR_REGISTER_COMMUNICATION)

    # ------------------------------------------------------------ process data
    def _mapping(self, index: int) -> list[tuple[ODVariable, int, int]]:
        count = self.node.get_data(index, 0)[0]
        out = []
        for sub in range(1, count + 1):
            entry = int.from_bytes(self.node.get_data(index, sub), "little")
            obj_index, obj_sub, bits = entry >> 16, (entry >> 8) & 0xFF, entry & 0xFF
            var = self.node.object_dictionary[obj_index]
            if not isinstance(var, ODVariable):
                var = var[obj_sub]
            out.append((var, obj_index, bits))
        return out

    def _cob(self, comm_index: int) -> int | None:
        cob = int.from_bytes(self.node.get_data(comm_index, 1), "little")
        return None if cob & PDO_NOT_VALID else cob & 0x7FF

    def _remap(self) -> None:
        """(Re)subscribe the RPDOs as their communication records say."""
        net = self.node.network
        for cob in self._rpdo_subscriptions:
            net.unsubscribe(cob, self._on_rpdo)
        self._rpdo_subscriptions = []
        self._rpdo_maps: dict[int, list[tuple[ODVariable, int, int]]] = {}
        for n in range(4):
            cob = self._cob(od.RPDO_COMMUNICATION + n)
            if cob is None:
                continue
            self._rpdo_maps[cob] = self._mapping(od.RPDO_MAPPING + n)
            net.subscribe(cob, self._on_rpdo)
            self._rpdo_subscriptions.append(cob)
        self._pending_remap = False

    def _on_rpdo(self, can_id: int, data: bytearray, timestamp: float) -> None:  # noqa: ARG002
        if not self.operational:
            return
        offset = 0
        for var, index, bits in self._rpdo_maps.get(can_id, []):
            n = bits // 8
            if offset + n > len(data):
                return
            self._apply_write(index, var.subindex, var.decode_raw(bytes(data[offset:offset + n])))
            offset += n

    def on_sync(self) -> None:
        """Send the synchronous TPDOs (the actual values were set just before)."""
        if getattr(self, "_pending_remap", False):
            self._remap()
        if not self.operational:
            return
        if self._tpdo_cache is None:
            cache = []
            for n in range(4):
                cob = self._cob(od.TPDO_COMMUNICATION + n)
                trans = self.node.get_data(od.TPDO_COMMUNICATION + n, 2)[0]
                if cob is not None and 1 <= trans <= 240:
                    cache.append((cob, self._mapping(od.TPDO_MAPPING + n)))
            self._tpdo_cache = cache
        for cob, mapping in self._tpdo_cache:
            payload = b"".join(var.encode_raw(self._live(index) or 0) for var, index, _ in mapping)
            self.node.network.send_message(cob, payload)


def od_is_pdo(index: int) -> bool:
    return 0x1400 <= index <= 0x1BFF
