"""The CiA 402 (IEC 61800-7-201) drive profile: object indices, the power
state machine's states (decoded from the statusword 0x6041), the
controlword 0x6040 commands and the modes of operation (no I/O here).

The state machine (CiA 402 figure "state machine"):

    NOT_READY_TO_SWITCH_ON -> SWITCH_ON_DISABLED      (automatic)
    SWITCH_ON_DISABLED  --shutdown-->  READY_TO_SWITCH_ON
    READY_TO_SWITCH_ON  --switch on--> SWITCHED_ON
    SWITCHED_ON         --enable operation--> OPERATION_ENABLED
    OPERATION_ENABLED   --quick stop--> QUICK_STOP_ACTIVE
    QUICK_STOP_ACTIVE   --enable operation--> OPERATION_ENABLED (quick stop option code 5..8)
    any                 --fault--> FAULT_REACTION_ACTIVE -> FAULT
    FAULT               --fault reset (rising edge of bit 7)--> SWITCH_ON_DISABLED
"""
from __future__ import annotations

from enum import Enum, IntEnum

# ---------------------------------------------------------------- CiA 301 objects
DEVICE_TYPE = 0x1000
ERROR_REGISTER = 0x1001
COB_ID_SYNC = 0x1005
COMMUNICATION_CYCLE_PERIOD = 0x1006      # [us]
COB_ID_EMCY = 0x1014
CONSUMER_HEARTBEAT_TIME = 0x1016         # sub n: node id << 16 | time [ms]
PRODUCER_HEARTBEAT_TIME = 0x1017         # [ms]
IDENTITY = 0x1018
RPDO_COMMUNICATION = 0x1400
RPDO_MAPPING = 0x1600
TPDO_COMMUNICATION = 0x1800
TPDO_MAPPING = 0x1A00

# ---------------------------------------------------------------- CiA 402 objects
ERROR_CODE = 0x603F
CONTROLWORD = 0x6040
STATUSWORD = 0x6041
QUICK_STOP_OPTION_CODE = 0x605A
MODES_OF_OPERATION = 0x6060
MODES_OF_OPERATION_DISPLAY = 0x6061
POSITION_ACTUAL = 0x6064                 # [increments]
VELOCITY_ACTUAL = 0x606C                 # [velocity units]
TARGET_TORQUE = 0x6071                   # [per mille of rated torque]
MAX_TORQUE = 0x6072                      # [per mille of rated torque]
MOTOR_RATED_TORQUE = 0x6076              # [mN m]
TORQUE_ACTUAL = 0x6077                   # [per mille of rated torque]
TORQUE_SLOPE = 0x6087                    # [per mille of rated torque per s]
SUPPORTED_DRIVE_MODES = 0x6502

#: the device type's low word for a CiA 402 drive
PROFILE_402 = 0x0192
#: quick stop option code: decelerate on the quick stop ramp and stay in QUICK_STOP_ACTIVE
QUICK_STOP_STAY = 6


class Mode(IntEnum):
    """Modes of operation (0x6060) and their bit in supported drive modes (0x6502)."""

    PROFILE_POSITION = 1
    PROFILE_VELOCITY = 3
    PROFILE_TORQUE = 4
    HOMING = 6
    CYCLIC_SYNC_POSITION = 8
    CYCLIC_SYNC_VELOCITY = 9
    CYCLIC_SYNC_TORQUE = 10

    @property
    def supported_bit(self) -> int:
        """Bit of 0x6502 that says this mode is supported."""
        return {1: 0, 3: 2, 4: 3, 6: 5, 8: 7, 9: 8, 10: 9}[int(self)]


class State(str, Enum):
    NOT_READY_TO_SWITCH_ON = "not ready to switch on"
    SWITCH_ON_DISABLED = "switch on disabled"
    READY_TO_SWITCH_ON = "ready to switch on"
    SWITCHED_ON = "switched on"
    OPERATION_ENABLED = "operation enabled"
    QUICK_STOP_ACTIVE = "quick stop active"
    FAULT_REACTION_ACTIVE = "fault reaction active"
    FAULT = "fault"


#: (mask, value) of the statusword for each state (CiA 402 table "statusword")
_STATUS_PATTERNS: tuple[tuple[int, int, State], ...] = (
    (0x4F, 0x00, State.NOT_READY_TO_SWITCH_ON),
    (0x4F, 0x40, State.SWITCH_ON_DISABLED),
    (0x6F, 0x21, State.READY_TO_SWITCH_ON),
    (0x6F, 0x23, State.SWITCHED_ON),
    (0x6F, 0x27, State.OPERATION_ENABLED),
    (0x6F, 0x07, State.QUICK_STOP_ACTIVE),
    (0x4F, 0x0F, State.FAULT_REACTION_ACTIVE),
    (0x4F, 0x08, State.FAULT),
)

#: the statusword bits a drive shows in each state (the emulator writes these)
STATUSWORD_OF: dict[State, int] = {s: v for _, v, s in _STATUS_PATTERNS}
STATUS_VOLTAGE_ENABLED = 0x10            # bit 4
STATUS_REMOTE = 0x200                    # bit 9
STATUS_WARNING = 0x80                    # bit 7


def decode_state(statusword: int) -> State | None:
    """The power state the statusword shows (None: not a valid pattern)."""
    for mask, value, state in _STATUS_PATTERNS:
        if statusword & mask == value:
            return state
    return None


class Command(IntEnum):
    """Controlword values of the device control commands."""

    DISABLE_VOLTAGE = 0x00
    QUICK_STOP = 0x02
    SHUTDOWN = 0x06
    SWITCH_ON = 0x07
    DISABLE_OPERATION = 0x07
    ENABLE_OPERATION = 0x0F
    FAULT_RESET = 0x80


def decode_command(controlword: int) -> Command | None:
    """The command a controlword gives (CiA 402 table "device control commands");
    FAULT_RESET is the bit 7 alone (the caller detects the rising edge)."""
    cw = controlword & 0x8F
    if cw & 0x80:
        return Command.FAULT_RESET
    if cw & 0x02 == 0:
        return Command.DISABLE_VOLTAGE
    if cw & 0x06 == 0x02:
        return Command.QUICK_STOP
    if cw & 0x0F == 0x06 or cw & 0x0F == 0x0E:
        return Command.SHUTDOWN
    if cw & 0x0F == 0x07:
        return Command.SWITCH_ON
    if cw & 0x0F == 0x0F:
        return Command.ENABLE_OPERATION
    return None


#: next command towards OPERATION_ENABLED from each state (None: wait / nothing to send)
_TOWARDS_ENABLED: dict[State, Command | None] = {
    State.NOT_READY_TO_SWITCH_ON: None,           # the drive leaves it by itself
    State.SWITCH_ON_DISABLED: Command.SHUTDOWN,
    State.READY_TO_SWITCH_ON: Command.SWITCH_ON,
    State.SWITCHED_ON: Command.ENABLE_OPERATION,
    State.OPERATION_ENABLED: None,
    State.QUICK_STOP_ACTIVE: Command.ENABLE_OPERATION,
    State.FAULT_REACTION_ACTIVE: None,            # the drive goes to FAULT by itself
    State.FAULT: Command.FAULT_RESET,
}


def next_command_to_enable(state: State) -> Command | None:
    """The command that moves a drive in `state` one transition towards
    OPERATION_ENABLED (a FAULT is reset first)."""
    return _TOWARDS_ENABLED[state]


def transition(state: State, command: Command, quick_stop_option: int = QUICK_STOP_STAY) -> State:
    """The drive's next state after `command` in `state` (the emulator's state
    machine, CiA 402 transitions 2-16; FAULT_RESET is assumed a rising edge).

    A command that has no transition from `state` leaves it unchanged."""
    s, c = state, command
    if s in (State.FAULT_REACTION_ACTIVE, State.NOT_READY_TO_SWITCH_ON):
        return s
    if s == State.FAULT:
        return State.SWITCH_ON_DISABLED if c == Command.FAULT_RESET else s
    if c == Command.DISABLE_VOLTAGE:
        return State.SWITCH_ON_DISABLED                                   # 7, 9, 10, 12
    if c == Command.QUICK_STOP:
        if s == State.OPERATION_ENABLED:
            return State.QUICK_STOP_ACTIVE                                # 11
        return State.SWITCH_ON_DISABLED if s != State.QUICK_STOP_ACTIVE else s  # 7, 10
    if c == Command.SHUTDOWN:
        return State.READY_TO_SWITCH_ON if s != State.QUICK_STOP_ACTIVE else s  # 2, 6, 8
    if c == Command.SWITCH_ON:
        if s == State.READY_TO_SWITCH_ON:
            return State.SWITCHED_ON                                      # 3
        if s == State.OPERATION_ENABLED:
            return State.SWITCHED_ON                                      # 5 (disable operation)
        return s
    if c == Command.ENABLE_OPERATION:
        if s == State.SWITCHED_ON:
            return State.OPERATION_ENABLED                                # 4
        if s == State.QUICK_STOP_ACTIVE and 5 <= quick_stop_option <= 8:
            return State.OPERATION_ENABLED                                # 16
        return s
    return s
