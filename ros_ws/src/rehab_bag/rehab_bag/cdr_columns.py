"""Vectorised CDR decoding: the numeric fields of many messages as numpy columns.

Messages of one topic that share a byte layout (same length, same string and
sequence-length bytes — in a session that is nearly every message) are
stacked into one ``(N, bytes)`` array and their numeric fields are read as
column slices. The layout is worked out from the field definitions and one
message decoded by rosbags (:func:`make_layout`), and checked against that
message; anything that does not fit falls back to rosbags' own
``deserialize_cdr`` per message (:func:`decode_topic`), so the result equals
rosbags' decoding. :class:`~rehab_bag.reader.BagStream` and
:func:`~rehab_bag.session.load_session` read through these.
"""
from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from rosbags.interfaces import Nodetype
from rosbags.typesys.store import Typestore

__all__ = ["Group", "Layout", "columns", "decode_topic", "getpath", "make_layout", "scalars", "stamps_ns"]

SEC = "header.stamp.sec"
NSEC = "header.stamp.nanosec"

#: numpy kinds of the CDR primitive types (byte order added per message).
_PRIMITIVES: dict[str, str] = {
    "bool": "u1",
    "byte": "u1",
    "char": "u1",
    "int8": "i1",
    "uint8": "u1",
    "int16": "i2",
    "uint16": "u2",
    "int32": "i4",
    "uint32": "u4",
    "int64": "i8",
    "uint64": "u8",
    "float32": "f4",
    "float64": "f8",
}

#: layouts tried per message length before the rest is decoded one by one.
_MAX_LAYOUTS_PER_LENGTH = 8


class _Unsupported(Exception):
    """The message cannot be decoded by the column path."""


@dataclass
class Layout:
    """Byte layout shared by the messages that match it."""

    size: int
    #: numeric fields: path -> (offset in the raw message, dtype, count, is_scalar)
    fields: dict[str, tuple[int, np.dtype, int, bool]]
    #: string sequences and strings: path -> values
    strings: dict[str, Any]
    #: byte positions that must equal the template's, and their values
    fixed_idx: NDArray[np.intp]
    fixed_val: NDArray[np.uint8]


@dataclass
class Group:
    """Messages decoded together: row indices into the topic's message list."""

    rows: NDArray[np.intp]
    values: dict[str, NDArray[Any]]
    names: tuple[str, ...]
    #: requested string fields, one value for the whole group
    strings: dict[str, Any] = field(default_factory=dict)


def _align(pos: int, size: int) -> int:
    return (pos + size - 1) & -size


class _LayoutWalk:
    """Walks one decoded message along its field definitions, recording where each field's bytes
    are (CDR alignment: each primitive on a multiple of its size, after the 4-byte header)."""

    def __init__(self, store: Typestore, order: str) -> None:
        self.store = store
        self.order = order
        self.fields: dict[str, tuple[int, np.dtype, int, bool]] = {}
        self.strings: dict[str, Any] = {}
        self.fixed: list[tuple[int, int]] = [(0, 2)]  # encapsulation kind (byte order)

    def _dtype(self, typ: str) -> np.dtype:
        if typ not in _PRIMITIVES:
            raise _Unsupported(typ)
        return np.dtype(self.order + _PRIMITIVES[typ])

    def _string(self, value: str, pos: int) -> int:
        pos = _align(pos, 4)
        n = 4 + len(value.encode("utf-8")) + 1
        self.fixed.append((pos + 4, n))
        return pos + n

    def _base(self, typ: str, value: Any, pos: int, path: str) -> int:
        if typ == "string":
            self.strings[path] = value
            return self._string(value, pos)
        dt = self._dtype(typ)
        pos = _align(pos, dt.itemsize)
        self.fields[path] = (pos + 4, dt, 1, True)
        return pos + dt.itemsize

    def _array(self, kind: Any, arg: Any, value: Any, pos: int, path: str) -> int:
        (subkind, subarg), count = arg
        if kind == Nodetype.SEQUENCE:
            pos = _align(pos, 4)
            self.fixed.append((pos + 4, 4))  # the sequence length
            pos += 4
            count = len(value)
        if subkind != Nodetype.BASE:
            raise _Unsupported(path)
        if subarg[0] == "string":
            for item in value:
                pos = self._string(item, pos)
            self.strings[path] = tuple(value)
            return pos
        dt = self._dtype(subarg[0])
        if count:
            pos = _align(pos, dt.itemsize)
        self.fields[path] = (pos + 4, dt, count, False)
        return pos + int(count) * dt.itemsize

    def walk(self, typename: str, obj: Any, pos: int, prefix: str) -> int:
        """The position after ``obj``'s fields, from ``pos`` (offsets after the header)."""
        fdefs: list[tuple[str, tuple[Any, Any]]] = self.store.fielddefs[typename][1]  # rosbags' union is too narrow
        for fname, (kind, arg) in fdefs:
            value, path = getattr(obj, fname), prefix + fname
            if kind == Nodetype.BASE:
                pos = self._base(arg[0], value, pos, path)
            elif kind == Nodetype.NAME:
                pos = self.walk(arg, value, pos, path + ".")
            elif kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
                pos = self._array(kind, arg, value, pos, path)
            else:  # pragma: no cover - no other node types
                raise _Unsupported(path)
        return pos


def _reproduces(raw: bytes, msg: Any, fields: dict[str, tuple[int, np.dtype, int, bool]]) -> bool:
    """Whether the numeric fields read at their offsets equal rosbags' decoding of ``raw``."""
    for path, (off, dt, count, _scalar) in fields.items():
        got = np.frombuffer(raw, dtype=dt, count=count, offset=off)
        want = np.asarray(getpath(msg, path)).reshape(-1)
        native = dt.newbyteorder("=")
        if got.astype(native).tobytes() != want.astype(native).tobytes():
            return False
    return True


def make_layout(store: Typestore, msgtype: str, raw: bytes) -> tuple[Layout | None, Any]:
    """Layout of ``raw`` (and the message rosbags decodes from it).

    Returns ``(None, msg)`` when the type has parts the column path does not
    handle (sequences of messages) or the layout does not reproduce rosbags'
    decoding of this message.
    """
    msg = store.deserialize_cdr(raw, msgtype)
    if len(raw) < 4 or raw[0] != 0 or raw[1] not in (0, 1):
        return None, msg
    w = _LayoutWalk(store, "<" if raw[1] == 1 else ">")
    try:
        end = w.walk(msgtype, msg, 0, "") + 4
    except _Unsupported:
        return None, msg
    if not end <= len(raw) <= end + 3 or not _reproduces(raw, msg, w.fields):
        return None, msg
    fixed_idx = np.concatenate([np.arange(a, a + n, dtype=np.intp) for a, n in w.fixed])
    fixed_val = np.frombuffer(raw, dtype=np.uint8)[fixed_idx].copy()
    return Layout(len(raw), w.fields, w.strings, fixed_idx, fixed_val), msg


def getpath(obj: Any, path: str) -> Any:
    for part in path.split("."):
        obj = getattr(obj, part)
    return obj


def decode_topic(
    raws: Sequence[bytes],
    msgtype: str,
    store: Typestore,
    wanted: Sequence[str],
    names_path: str = "name",
    string_paths: Sequence[str] = (),
) -> list[Group]:
    """Decode the ``wanted`` numeric fields of all messages of one topic.

    ``string_paths`` are string fields wanted too: messages of one group
    share them (they are part of the byte layout).
    """
    n = len(raws)
    if n == 0:
        return []
    lengths = np.fromiter(map(len, raws), dtype=np.int64, count=n)
    groups: list[Group] = []
    slow: list[int] = []
    for size in np.unique(lengths):
        idx = np.nonzero(lengths == size)[0]
        joined = b"".join(raws) if idx.size == n else b"".join([raws[i] for i in idx])
        buf = np.frombuffer(joined, dtype=np.uint8).reshape(idx.size, int(size))
        pending = np.arange(idx.size)
        tries = 0
        while pending.size and tries < _MAX_LAYOUTS_PER_LENGTH:
            tries += 1
            layout, _ = make_layout(store, msgtype, raws[idx[pending[0]]])
            if layout is None:
                slow.append(int(idx[pending[0]]))
                pending = pending[1:]
                continue
            sub = buf if pending.size == idx.size else buf[pending]
            match = np.all(sub[:, layout.fixed_idx] == layout.fixed_val, axis=1)
            rows_buf = sub if match.all() else sub[match]
            values: dict[str, NDArray[Any]] = {}
            for path in wanted:
                if path not in layout.fields:
                    continue
                off, dt, count, scalar = layout.fields[path]
                block = np.ascontiguousarray(rows_buf[:, off : off + count * dt.itemsize])
                arr = block.view(dt).reshape(rows_buf.shape[0], count)
                arr = arr.astype(dt.newbyteorder("="), copy=False)
                values[path] = arr[:, 0] if scalar else arr
            names = layout.strings.get(names_path, ())
            strs = {p: layout.strings[p] for p in string_paths if p in layout.strings}
            groups.append(Group(idx[pending[match]], values, tuple(names), strs))
            pending = pending[~match]
        slow.extend(int(i) for i in idx[pending])
    if slow:
        groups.extend(_decode_slow(raws, sorted(slow), msgtype, store, wanted, names_path, string_paths))
    return groups


def _decode_slow(
    raws: Sequence[bytes],
    rows: Iterable[int],
    msgtype: str,
    store: Typestore,
    wanted: Sequence[str],
    names_path: str,
    string_paths: Sequence[str] = (),
) -> list[Group]:
    """rosbags' per-message decoding, grouped by names, strings and array lengths."""
    buckets: dict[tuple[Any, ...], tuple[list[int], list[list[Any]]]] = {}
    for i in rows:
        msg = store.deserialize_cdr(raws[i], msgtype)
        vals: list[Any] = []
        for path in wanted:
            try:
                vals.append(np.asarray(getpath(msg, path)))
            except AttributeError:
                vals.append(None)
        names = tuple(getattr(msg, names_path, ()) or ())
        strs = []
        for path in string_paths:
            try:
                value = getpath(msg, path)
            except AttributeError:
                continue
            strs.append((path, tuple(value) if isinstance(value, list) else value))
        key = (names, tuple(strs), tuple(None if v is None else v.shape for v in vals))
        bucket = buckets.setdefault(key, ([], []))
        bucket[0].append(i)
        bucket[1].append(vals)
    groups = []
    for (names, strs, _), (idx, rowvals) in buckets.items():
        values = {}
        for k, path in enumerate(wanted):
            if rowvals[0][k] is None:
                continue
            values[path] = np.stack([r[k] for r in rowvals])
        groups.append(Group(np.asarray(idx, dtype=np.intp), values, names, dict(strs)))
    return groups


def stamps_ns(groups: list[Group], n: int) -> NDArray[np.int64]:
    ns = np.zeros(n, dtype=np.int64)
    for g in groups:
        sec = g.values[SEC].astype(np.int64)
        nsec = g.values[NSEC].astype(np.int64)
        ns[g.rows] = sec * 1_000_000_000 + nsec
    return ns


def columns(
    groups: list[Group], n: int, path: str, joint_names: Sequence[str]
) -> NDArray[np.float64]:
    """(n, J) float array of a per-joint field, columns by joint name."""
    out = np.full((n, len(joint_names)), np.nan, dtype=np.float64)
    col_of = {name: j for j, name in enumerate(joint_names)}
    for g in groups:
        arr = g.values.get(path)
        if arr is None or arr.ndim != 2 or arr.shape[1] != len(g.names) or arr.shape[1] == 0:
            continue  # empty or malformed array: NaN
        src = [k for k, name in enumerate(g.names) if name in col_of]
        dst = [col_of[g.names[k]] for k in src]
        if src:
            out[np.ix_(g.rows, dst)] = arr[:, src]
    return out


def scalars(groups: list[Group], n: int, path: str, dtype: type) -> NDArray[Any]:
    out: NDArray[Any] = np.zeros(n, dtype=dtype)
    for g in groups:
        if path in g.values:
            out[g.rows] = g.values[path]
    return out
