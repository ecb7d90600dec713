"""The process data the driver maps on every drive, and its byte codec.

    RPDO1 (0x200 + id, asynchronous: acted on at reception)
        controlword 0x6040 (u16), target torque 0x6071 (i16)
    TPDO1 (0x180 + id, synchronous: sampled and sent at every SYNC)
        statusword 0x6041 (u16), torque actual 0x6077 (i16), position actual 0x6064 (i32)
    TPDO2 (0x280 + id, synchronous)
        velocity actual 0x606C (i32)

A mapping entry is ``index << 16 | subindex << 8 | bits`` (CiA 301). The
codec is ``struct`` on these fixed layouts: one pack or unpack per frame.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass

from rehab_hw_canopen import cia402 as od

#: transmission types (CiA 301): 1 = synchronous every SYNC, 255 = event-driven / asynchronous
SYNCHRONOUS = 1
ASYNCHRONOUS = 255
PDO_NOT_VALID = 0x80000000


@dataclass(frozen=True)
class PdoSpec:
    number: int                                 # 1-based PDO number
    receive: bool                               # RPDO (master -> drive) or TPDO
    cob_base: int                               # COB-ID = cob_base + node id
    transmission: int
    objects: tuple[tuple[int, int, int], ...]   # (index, subindex, bits)
    fmt: str                                    # struct format of the payload

    @property
    def communication_index(self) -> int:
        return (od.RPDO_COMMUNICATION if self.receive else od.TPDO_COMMUNICATION) + self.number - 1

    @property
    def mapping_index(self) -> int:
        return (od.RPDO_MAPPING if self.receive else od.TPDO_MAPPING) + self.number - 1

    def entries(self) -> list[int]:
        return [mapping_entry(i, s, b) for i, s, b in self.objects]

    def cob_id(self, node_id: int) -> int:
        return self.cob_base + node_id

    @property
    def struct(self) -> struct.Struct:
        return struct.Struct(self.fmt)


def mapping_entry(index: int, subindex: int, bits: int) -> int:
    return (index << 16) | (subindex << 8) | bits


def describe_entry(entry: int) -> str:
    return f"0x{entry >> 16:04X}:{(entry >> 8) & 0xFF:02X} ({entry & 0xFF} bits)"


RPDO1 = PdoSpec(1, True, 0x200, ASYNCHRONOUS, ((od.CONTROLWORD, 0, 16), (od.TARGET_TORQUE, 0, 16)), "<Hh")
TPDO1 = PdoSpec(1, False, 0x180, SYNCHRONOUS,
                ((od.STATUSWORD, 0, 16), (od.TORQUE_ACTUAL, 0, 16), (od.POSITION_ACTUAL, 0, 32)), "<Hhi")
TPDO2 = PdoSpec(2, False, 0x280, SYNCHRONOUS, ((od.VELOCITY_ACTUAL, 0, 32),), "<i")
LAYOUT: tuple[PdoSpec, ...] = (RPDO1, TPDO1, TPDO2)
TPDOS: tuple[PdoSpec, ...] = tuple(p for p in LAYOUT if not p.receive)
RPDOS: tuple[PdoSpec, ...] = tuple(p for p in LAYOUT if p.receive)
