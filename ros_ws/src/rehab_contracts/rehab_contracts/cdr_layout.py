"""CDR from fixed per-topic layouts, without a message object per message.

A loop topic's message has the same shape every period of a session (the
same joint names, frame, law name; sequences of the same length), so its
CDR (XCDR1, little endian, as ROS 2 lays it out: primitives aligned to
their size from the byte after the 4-byte encapsulation header, strings and
sequence lengths to 4) is one :class:`struct.Struct` whose constant parts
(names, frame ids, sequence lengths, padding) are filled once. Packing a
message is a slice assignment per varying field and one ``pack``: a few µs
where building an rclpy message and serializing it costs tens.

The bytes are *canonical* (rehab_bag.cdr_canonical: padding zeroed, the
data padded to a multiple of 4): what the recorder writes for a message
that came over DDS, so a bag is the same whichever way its messages came.
They are valid CDR for ``Publisher.publish`` (raw) and any reader.

A layout is a list of fields:

- ``("i32",)``, ``("u32",)``, ``("u64",)``, ``("f64",)``, ``("u8",)``,
  ``("bool",)``: one varying scalar;
- ``("f64s", n)``: a varying float64 sequence of fixed length n (n = 0: an
  empty sequence, no value to give);
- ``("str", value)``, ``("strs", values)``: a constant string or string
  sequence (a layout whose strings change is a new layout: :class:`LayoutCache`);
- ``("len", n)``: the constant length of a sequence of structs, whose
  fields follow it, n times.
"""
from __future__ import annotations

import struct
from collections.abc import Sequence
from typing import Any

ENCAPSULATION = b"\x00\x01\x00\x00"   # CDR little endian
_SCALARS = {"i32": ("i", 4), "u32": ("I", 4), "u64": ("Q", 8), "f64": ("d", 8), "u8": ("B", 1),
            "bool": ("?", 1)}


class Layout:
    """One message shape; :meth:`pack` fills the varying fields in order."""

    def __init__(self, fields: Sequence[tuple]) -> None:
        fmt: list[str] = ["<4s"]
        args: list[Any] = [ENCAPSULATION]
        self.slots: list[tuple[int, int]] = []     # (index in args, length; 0 = scalar)
        pos = 0

        def align(size: int) -> None:
            nonlocal pos
            pad = -pos % size
            if pad:
                fmt.append(f"{pad}x")
                pos += pad

        def const_u32(value: int) -> None:
            nonlocal pos
            align(4)
            fmt.append("I")
            args.append(value)
            pos += 4

        def const_string(value: str) -> None:
            nonlocal pos
            data = value.encode() + b"\x00"
            const_u32(len(data))
            fmt.append(f"{len(data)}s")
            args.append(data)
            pos += len(data)

        for f in fields:
            kind = f[0]
            if kind in _SCALARS:
                code, size = _SCALARS[kind]
                align(size)
                fmt.append(code)
                self.slots.append((len(args), 0))
                args.append(0)
                pos += size
            elif kind == "f64s":
                n = int(f[1])
                const_u32(n)
                if n:
                    align(8)
                    fmt.append(f"{n}d")
                    self.slots.append((len(args), n))
                    args.extend([0.0] * n)
                    pos += 8 * n
            elif kind == "len":            # a sequence's constant length (of structs: their fields follow)
                const_u32(int(f[1]))
            elif kind == "str":
                const_string(str(f[1]))
            elif kind == "strs":
                const_u32(len(f[1]))
                for s in f[1]:
                    const_string(str(s))
            else:
                raise ValueError(f"unknown CDR layout field {f!r}")
        pad = -(pos + 4) % 4
        if pad:
            fmt.append(f"{pad}x")
        self.struct = struct.Struct("".join(fmt))
        self.args = args
        self.size = self.struct.size
        self.pack = self._compile()

    def _compile(self) -> Any:
        """pack(v0, v1, ...): one ``Struct.pack`` call on the constants and the
        values spread in place (a function made for this layout: no loop over
        the fields, no list to fill, per message)."""
        starts = {i: (j, n) for j, (i, n) in enumerate(self.slots)}
        names: dict[str, Any] = {"_pack": self.struct.pack}
        parts: list[str] = []
        i = 0
        while i < len(self.args):
            if i in starts:
                j, n = starts[i]
                parts.append(f"v{j}" if n == 0 else f"*v{j}")
                i += max(n, 1)
            else:
                names[f"c{i}"] = self.args[i]
                parts.append(f"c{i}")
                i += 1
        params = ", ".join(f"v{j}" for j in range(len(self.slots)))
        source = f"def pack({params}):\n    return _pack({', '.join(parts)})\n"
        exec(source, names)  # noqa: S102 - the source is built here from field indices, nothing from outside
        pack = names["pack"]
        pack.__doc__ = "The message's CDR; one value per varying field (a sequence for ``f64s``)."
        return pack


class LayoutCache:
    """Layouts of one message type keyed by their constant strings (a law's
    name, a plan id), built on first use; bounded."""

    def __init__(self, build, limit: int = 64) -> None:
        self.build, self.limit = build, limit
        self.layouts: dict[Any, Layout] = {}

    def get(self, key: Any) -> Layout:
        lay = self.layouts.get(key)
        if lay is None:
            if len(self.layouts) >= self.limit:
                self.layouts.clear()
            lay = self.layouts[key] = self.build(*key) if isinstance(key, tuple) else self.build(key)
        return lay


# --------------------------------------------------------------- the loop topics' shapes
def header(frame_id: str = "") -> list[tuple]:
    """std_msgs/Header: stamp (sec, nanosec) varying, frame_id constant."""
    return [("i32",), ("u32",), ("str", frame_id)]


def joint_state(names: Sequence[str], position: bool = True, velocity: bool = True, effort: bool = True,
                frame_id: str = "") -> Layout:
    """sensor_msgs/JointState (a missing field is an empty sequence)."""
    n = len(names)
    return Layout([*header(frame_id), ("strs", list(names)), ("f64s", n if position else 0),
                   ("f64s", n if velocity else 0), ("f64s", n if effort else 0)])


def wrench_stamped(frame_id: str) -> Layout:
    """geometry_msgs/WrenchStamped: force x y z and torque x y z."""
    return Layout([*header(frame_id), ("f64",), ("f64",), ("f64",), ("f64",), ("f64",), ("f64",)])


def clock() -> Layout:
    """rosgraph_msgs/Clock."""
    return Layout([("i32",), ("u32",)])


def reference(names: Sequence[str], plan_id: str) -> Layout:
    """rehab_msgs/Reference: step, position, velocity, acceleration, method, repetition vary."""
    n = len(names)
    return Layout([*header(), ("u64",), ("strs", list(names)), ("f64s", n), ("f64s", n), ("f64s", n), ("u8",),
                   ("str", plan_id), ("u32",)])


def effort_command(names: Sequence[str], law: str, commander: str) -> Layout:
    """rehab_msgs/EffortCommand: step, effort and claim vary."""
    return Layout([*header(), ("u64",), ("strs", list(names)), ("f64s", len(names)), ("str", law),
                   ("str", commander), ("u64",)])


def interaction_state(names: Sequence[str]) -> Layout:
    """rehab_msgs/InteractionState: every field but the names varies."""
    n = len(names)
    return Layout([*header(), ("u64",), ("strs", list(names)), ("f64s", n), ("f64s", n), ("f64",), ("f64",),
                   ("f64",), ("f64",), ("f64",), ("u8",)])


def pstil_state(names: Sequence[str]) -> Layout:
    """rehab_msgs/PstilState."""
    n = len(names)
    return Layout([*header(), ("u64",), ("strs", list(names)), *[("f64s", n)] * 6, ("f64",), ("u8",)])


def safety_status(source: str, state_name: str, reason: str, commander: str,
                  saturated_joints: Sequence[str]) -> Layout:
    """rehab_msgs/SafetyStatus: the strings constant (a change of state or
    reason is a new layout: :class:`LayoutCache`); stamp, state,
    stop_category, latched, the nine counters from step to commander_faults
    and saturations vary, in that order."""
    return Layout([*header(), ("str", source), ("u8",), ("str", state_name), ("u8",), ("str", reason), ("bool",),
                   *[("u64",)] * 9, ("str", commander), ("u64",), ("strs", list(saturated_joints))])


def tf_message(frames: Sequence[tuple[str, str]]) -> Layout:
    """tf2_msgs/TFMessage of len(frames) transforms (parent, child): each
    one's stamp, translation x y z and rotation x y z w vary, in that order."""
    fields: list[tuple] = [("len", len(frames))]
    for parent, child in frames:
        fields += [*header(parent), ("str", child), *[("f64",)] * 7]
    return Layout(fields)


def stamp_parts(ns: int) -> tuple[int, int]:
    """(sec, nanosec) of a time in ns (builtin_interfaces/Time)."""
    return ns // 1_000_000_000, ns % 1_000_000_000
