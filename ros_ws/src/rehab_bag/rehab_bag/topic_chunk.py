"""What to decode of a topic (:class:`TopicSpec`) and what came out (:class:`TopicChunk`)
when a bag is streamed by :meth:`rehab_bag.reader.BagStream.chunks`."""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rehab_bag.cdr_columns import Group, columns, getpath, scalars

__all__ = ["TopicChunk", "TopicSpec"]


@dataclass(frozen=True)
class TopicSpec:
    """What to decode of one topic when streaming (:meth:`BagStream.chunks`).

    ``fields`` are numeric field paths (``"position"``, ``"wrench.force.x"``)
    decoded as columns; ``strings`` string fields wanted per row (``"law"``);
    with ``objects`` every message is deserialised by rosbags instead (for
    low-rate topics with nested sequences: safety, diagnostics, mode).
    ``stamp`` is the path of the message's time stamp.
    """

    msgtype: str
    fields: tuple[str, ...] = ()
    strings: tuple[str, ...] = ()
    objects: bool = False
    stamp: str = "header.stamp"
    names_path: str = "name"


@dataclass
class TopicChunk:
    """The messages of one topic in one chunk, decoded per its :class:`TopicSpec`."""

    topic: str
    spec: TopicSpec
    n: int
    groups: list[Group] = field(default_factory=list)
    #: deserialised messages (``spec.objects``) in reading order
    messages: list[Any] = field(default_factory=list)
    #: log times [ns], in reading order
    log_ns: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    #: the time of every message as :meth:`BagStream.chunks` chose it (header stamp or log time)
    time_ns: NDArray[np.int64] | None = None

    def stamps_ns(self) -> NDArray[np.int64]:
        """Time of every message [ns], in reading order: its header stamp, or its log time where the
        topic's stamps are not set (:class:`TimeCheck`)."""
        if self.time_ns is not None:
            return self.time_ns
        return self.header_ns()

    def header_ns(self) -> NDArray[np.int64]:
        """Header stamp of every message [ns], in reading order."""
        if self.spec.objects:
            out = np.zeros(self.n, dtype=np.int64)
            for i, msg in enumerate(self.messages):
                st = getpath(msg, self.spec.stamp)
                out[i] = int(st.sec) * 1_000_000_000 + int(st.nanosec)
            return out
        sec, nsec = self.spec.stamp + ".sec", self.spec.stamp + ".nanosec"
        out = np.zeros(self.n, dtype=np.int64)
        for g in self.groups:
            out[g.rows] = g.values[sec].astype(np.int64) * 1_000_000_000 + g.values[nsec].astype(np.int64)
        return out

    def columns(self, path: str, joint_names: Sequence[str]) -> NDArray[np.float64]:
        """(n, J) per-joint field, columns by joint name (NaN where absent)."""
        return columns(self.groups, self.n, path, joint_names)

    def scalars(self, path: str, dtype: type = np.float64) -> NDArray[Any]:
        """(n,) numeric field (0 where absent)."""
        return scalars(self.groups, self.n, path, dtype)

    def strings(self, path: str) -> list[Any]:
        """A string field of every message ('' where absent)."""
        out: list[Any] = [""] * self.n
        for g in self.groups:
            value = g.strings.get(path, "")
            for r in g.rows:
                out[r] = value
        return out

    def names(self) -> list[str]:
        """Joint names in the order they first appear."""
        seen: list[str] = []
        for g in sorted(self.groups, key=lambda g: int(g.rows.min())):
            seen.extend(x for x in g.names if x not in seen)
        return seen
