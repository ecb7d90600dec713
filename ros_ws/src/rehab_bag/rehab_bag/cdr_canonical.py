"""Canonical CDR: the same message gives the same bytes, whoever wrote it.

A message's CDR (XCDR1, as ROS 2 and rosbags lay it out: primitives aligned
to their size, strings and sequence lengths to 4, an empty sequence's
elements not aligned) leaves the alignment padding unspecified, and writers
differ there: Fast DDS on the wire leaves whatever its buffer held, rclpy's
``serialize_message`` returns the buffer rmw *calculated*, which is longer
than the data when a float64 sequence is empty (a JointState with only
efforts: 92 bytes on the wire, 100 from ``serialize_message``; rosbags
refuses the latter, "CDR message size mismatch").

The recorder writes every message in canonical form: padding zeroed, the
data cut to its exact size and padded to a multiple of 4 with zeros. So a
bag of a lockstep session has the same bytes whether its messages came over
DDS (one process per node) or from the direct bus (composed), and rosbags
reads both. The function for a type is generated once from the typestore's
field definitions and walks the bytes, not a decoded message (a few µs).
"""
from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rosbags.typesys.store import Typestore

_SIZES = {"bool": 1, "byte": 1, "char": 1, "int8": 1, "uint8": 1, "int16": 2, "uint16": 2, "int32": 4,
          "uint32": 4, "float32": 4, "int64": 8, "uint64": 8, "float64": 8}
_BASE, _NAME, _ARRAY, _SEQUENCE = 1, 2, 3, 4


class _Gen:
    """Python source of canon(b): b is a bytearray, offsets after the 4-byte header."""

    def __init__(self, store: Typestore) -> None:
        self.store, self.n = store, 0
        self.lines: list[str] = []

    def var(self) -> str:
        self.n += 1
        return f"v{self.n}"

    def emit(self, line: str, depth: int) -> None:
        self.lines.append("    " * depth + line)

    def align(self, size: int, depth: int) -> None:
        if size > 1:
            self.emit(f"q = (p + {size - 1}) & {-size}", depth)
            self.emit("b[4 + p:4 + q] = Z[:q - p]", depth)
            self.emit("p = q", depth)

    def string(self, depth: int) -> None:
        self.align(4, depth)
        self.emit("p += 4 + U(b, 4 + p)[0]", depth)

    def walk(self, typename: str, depth: int) -> None:
        fdefs: list[tuple[str, tuple[Any, Any]]] = self.store.fielddefs[typename][1]
        for _, (kind, arg) in fdefs:
            if kind == _BASE:
                if arg[0] == "string":
                    self.string(depth)
                else:
                    self.align(_SIZES[arg[0]], depth)
                    self.emit(f"p += {_SIZES[arg[0]]}", depth)
            elif kind == _NAME:
                self.walk(arg, depth)
            else:
                (subkind, subarg), count = arg
                n = self.var()
                if kind == _SEQUENCE:
                    self.align(4, depth)
                    self.emit(f"{n} = U(b, 4 + p)[0]", depth)
                    self.emit("p += 4", depth)
                else:
                    self.emit(f"{n} = {count}", depth)
                if subkind == _BASE and subarg[0] != "string":
                    size = _SIZES[subarg[0]]
                    self.emit(f"if {n}:", depth)
                    self.align(size, depth + 1)
                    self.emit(f"p += {size} * {n}", depth + 1)
                else:
                    self.emit(f"for _ in range({n}):", depth)
                    if subkind == _BASE:
                        self.string(depth + 1)
                    else:
                        self.walk(subarg, depth + 1)


def canonical_function(store: Typestore, typename: str) -> Callable[[Any], bytes]:
    """canon(raw) -> the canonical CDR of `raw` (a little-endian CDR message
    of `typename`); raw data it cannot walk is returned unchanged."""
    g = _Gen(store)
    g.emit("def walk(b):", 0)
    g.emit("p = 0", 1)
    g.walk(typename, 1)
    g.emit("return 4 + p", 1)
    import struct

    scope: dict[str, Any] = {"U": struct.Struct("<I").unpack_from, "Z": bytes(8)}
    exec("\n".join(g.lines), scope)  # noqa: S102 - generated from the typestore's own field definitions
    walk = scope["walk"]

    def canon(raw: Any) -> bytes:
        b = bytearray(raw)
        if len(b) < 4 or b[1] != 1:
            return bytes(raw)
        try:
            end = walk(b)
        except Exception:  # noqa: BLE001 - not this type's layout: keep the bytes as they came
            return bytes(raw)
        if end > len(b):
            return bytes(raw)
        pad = -end % 4
        return bytes(b[:end]) + bytes(pad)

    return canon
