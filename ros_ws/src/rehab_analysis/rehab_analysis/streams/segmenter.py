"""Segments of the timeline: maximal runs of one label, and totals per label, per kind.

Each segment holds the tracking indices of :mod:`rehab_analysis.indices`
(MAE, RMS, SAE of e = q − qd), MAT and the range of motion of its samples.
Reading the result (:meth:`Segmenter.result`, :meth:`Segmenter.runs`) does
not change the segmenter: the run still open is reported as if it closed
there, and more samples may follow.
"""
from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any, TypedDict

import numpy as np
from numpy.typing import NDArray

from rehab_analysis.indices import TrackingIndices
from rehab_analysis.streaming import RunningStats
from rehab_analysis.streams.labels import SEGMENT_KINDS, Labels

__all__ = ["KindResult", "KindSummary", "SegmentFigures", "SegmentRow", "SegmentStats", "SegmentSummary", "Segmenter"]


@dataclass(frozen=True)
class SegmentFigures:
    """One joint's figures over a segment; None without samples."""

    mae_rad: float | None
    rms_rad: float | None
    sae_rad: float | None
    mat_nm: float | None
    rom_min_rad: float | None
    rom_max_rad: float | None
    rom_rad: float | None


class SegmentSummary(TypedDict):
    """:class:`SegmentRow` as JSON (``per_joint``: :class:`SegmentFigures` as dicts)."""

    label: str
    start_s: float
    end_s: float
    duration_s: float
    samples: int
    segments: int
    per_joint: dict[str, dict[str, float | None]]


class KindSummary(TypedDict):
    """:class:`KindResult` as JSON."""

    source: str
    count: int
    truncated: bool
    segments: list[SegmentSummary]
    by_label: dict[str, SegmentSummary]


@dataclass(frozen=True)
class SegmentRow:
    """One segment (or the total of a label): times [s] from the analysis origin."""

    label: str
    start_s: float
    end_s: float
    duration_s: float
    samples: int
    segments: int
    per_joint: dict[str, SegmentFigures]

    def to_dict(self) -> SegmentSummary:
        return {"label": self.label, "start_s": self.start_s, "end_s": self.end_s,
                "duration_s": self.duration_s, "samples": self.samples, "segments": self.segments,
                "per_joint": {j: asdict(f) for j, f in self.per_joint.items()}}


@dataclass(frozen=True)
class KindResult:
    """The segments of one kind: the first ``cap`` listed, and the totals of every label."""

    source: str
    count: int
    truncated: bool
    segments: list[SegmentRow]
    by_label: dict[str, SegmentRow]

    def to_dict(self) -> KindSummary:
        return {"source": self.source, "count": self.count, "truncated": self.truncated,
                "segments": [s.to_dict() for s in self.segments],
                "by_label": {k: s.to_dict() for k, s in self.by_label.items()}}


class SegmentStats:
    """The figures of one segment (or of every segment of a label), per joint."""

    def __init__(self, joints: int) -> None:
        self.start_ns = 0
        self.end_ns = 0
        self.samples = 0
        self.segments = 0
        self.duration_ns = 0
        self.err = TrackingIndices(joints)
        self.tau = [RunningStats() for _ in range(joints)]
        self.q = [RunningStats() for _ in range(joints)]

    def add(self, ns: NDArray[np.int64], e: NDArray[Any], tau: NDArray[Any], q: NDArray[Any]) -> None:
        """Rows of one run, in time order: stamps, error, torque and position (n, J)."""
        if self.samples == 0:
            self.start_ns = int(ns[0])
        self.end_ns = int(ns[-1])
        self.samples += int(ns.size)
        self.err.add(e)
        for j, (st, sq) in enumerate(zip(self.tau, self.q, strict=True)):
            st.add(tau[:, j])
            sq.add(q[:, j])

    def merge(self, other: SegmentStats) -> None:
        if other.samples == 0:
            return
        self.start_ns = other.start_ns if self.samples == 0 else min(self.start_ns, other.start_ns)
        self.end_ns = max(self.end_ns, other.end_ns)
        self.samples += other.samples
        self.segments += other.segments
        self.duration_ns += other.duration_ns
        self.err.merge(other.err)
        for mine, theirs in zip(self.tau + self.q, other.tau + other.q, strict=True):
            mine.merge(theirs)

    def per_joint(self, joints: Sequence[str]) -> dict[str, SegmentFigures]:
        tr = self.err.result()
        out = {}
        for j, name in enumerate(joints):
            q = self.q[j]
            out[name] = SegmentFigures(tr.mae_rad[j], tr.rms_rad[j], tr.sae_rad[j], self.tau[j].peak,
                                       q.min if q.n else None, q.max if q.n else None,
                                       (q.max - q.min) if q.n else None)
        return out


class Segmenter:
    """Maximal runs of one label over the timeline, and totals per label."""

    def __init__(self, kind: str, labels: Labels, joints: int, cap: int) -> None:
        self.kind = kind
        self.labels = labels
        self.joints = joints
        self.cap = cap
        self.closed: list[tuple[int, SegmentStats]] = []
        self.current: tuple[int, SegmentStats] | None = None
        self.by_label: dict[int, SegmentStats] = {}
        self.count = 0
        self.truncated = False
        #: nominal period: the smallest stamp step seen (a run's duration counts it once)
        self.period_ns = 0

    def add(self, label: NDArray[np.int64], ns: NDArray[np.int64], e: NDArray[np.float64],
            tau: NDArray[np.float64], q: NDArray[np.float64]) -> None:
        n = label.size
        if n == 0:
            return
        if n >= 2:
            d = np.diff(ns)
            d = d[d > 0]
            if d.size:
                p = int(d.min())
                self.period_ns = p if not self.period_ns else min(self.period_ns, p)
        starts = np.flatnonzero(np.concatenate(([True], label[1:] != label[:-1])))
        ends = np.concatenate((starts[1:], [n]))
        for a, b in zip(starts.tolist(), ends.tolist(), strict=True):
            lab = int(label[a])
            if self.current is None or self.current[0] != lab:
                self._close()
                seg = SegmentStats(self.joints)
                seg.segments = 1
                self.current = (lab, seg)
                self.count += 1
            self.current[1].add(ns[a:b], e[a:b], tau[a:b], q[a:b])

    def _set_duration(self, seg: SegmentStats) -> None:
        seg.duration_ns = seg.end_ns - seg.start_ns + self.period_ns

    def _close(self) -> None:
        if self.current is None:
            return
        lab, seg = self.current
        self._set_duration(seg)
        self.by_label.setdefault(lab, SegmentStats(self.joints)).merge(seg)
        if len(self.closed) < self.cap:
            self.closed.append((lab, seg))
        else:
            self.truncated = True
        self.current = None

    def _view(self) -> tuple[list[tuple[int, SegmentStats]], dict[int, SegmentStats], bool]:
        """(closed segments, totals per label, truncated) as if the open run closed now, without closing it."""
        closed, by_label, truncated = list(self.closed), dict(self.by_label), self.truncated
        if self.current is not None:
            lab, seg = self.current[0], copy.deepcopy(self.current[1])
            self._set_duration(seg)
            total = copy.deepcopy(by_label[lab]) if lab in by_label else SegmentStats(self.joints)
            total.merge(seg)
            by_label[lab] = total
            if len(closed) < self.cap:
                closed.append((lab, seg))
            else:
                truncated = True
        return closed, by_label, truncated

    def result(self, joints: Sequence[str], origin_ns: int) -> KindResult:
        closed, by_label, truncated = self._view()

        def row(lab: int, s: SegmentStats) -> SegmentRow:
            return SegmentRow(self.labels.names[lab], (s.start_ns - origin_ns) * 1e-9, (s.end_ns - origin_ns) * 1e-9,
                              s.duration_ns * 1e-9, s.samples, s.segments, s.per_joint(joints))

        return KindResult(SEGMENT_KINDS[self.kind], self.count, truncated, [row(lab, s) for lab, s in closed],
                          {self.labels.names[lab]: row(lab, s) for lab, s in sorted(by_label.items())})

    def runs(self, origin_ns: int) -> list[tuple[float, float, str]]:
        """(start [s], end [s], label) of every listed segment."""
        closed, _, _ = self._view()
        return [((s.start_ns - origin_ns) * 1e-9, (s.start_ns + s.duration_ns - origin_ns) * 1e-9,
                 self.labels.names[lab]) for lab, s in closed]
