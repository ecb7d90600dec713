"""Streaming accumulators: the implementation of every tracking and torque index.

A session bag of any length is analysed in constant memory by feeding its
samples chunk by chunk, in increasing time, to these accumulators. Chunking
does not change what they give (sums up to floating-point summation order).
They are the one implementation of max |x|, Σ|x|, RMS, the consecutive-sample
rate and the windowed rate: :mod:`rehab_analysis.indices` composes them into
pan2013's and zhang2011's indices per joint, which the batch functions of
:mod:`rehab_analysis.metrics`, the per-segment figures of
:mod:`rehab_analysis.segments` and the session analysis all use.

Conventions as in :mod:`~rehab_analysis.metrics`: ``t`` [s] shape (n,),
strictly increasing across all chunks; values shape (n,) for one channel.
NaN values are skipped (a joint a message did not carry), so each
accumulator is one channel (one joint); make one per joint.

Plain numpy, no rclpy.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "Decimator",
    "RateMax",
    "RunningStats",
    "StatsSummary",
    "WindowRateMax",
]

#: slack of the windowed rate's look-up, as in metrics.mart_window.
_TIME_TOL_S = 1e-9


@dataclass(frozen=True)
class StatsSummary:
    """Peak |x|, RMS, mean, mean |x| and count of a :class:`RunningStats` with samples."""

    peak: float
    rms: float
    mean: float
    mean_abs: float
    samples: int



@dataclass
class RunningStats:
    """Count, max |x|, Σ|x|, Σx², Σx, min and max of the finite samples."""

    n: int = 0
    max_abs: float = -np.inf
    sum_abs: float = 0.0
    sum_sq: float = 0.0
    sum: float = 0.0
    min: float = np.inf
    max: float = -np.inf

    def add(self, x: NDArray[np.float64]) -> None:
        """Add the finite values of ``x`` (NaN/inf are skipped)."""
        x = np.asarray(x, dtype=np.float64)
        x = x[np.isfinite(x)]
        if x.size == 0:
            return
        a = np.abs(x)
        self.n += int(x.size)
        self.max_abs = max(self.max_abs, float(a.max()))
        self.sum_abs += float(a.sum())
        self.sum_sq += float(np.dot(x, x))
        self.sum += float(x.sum())
        self.min = min(self.min, float(x.min()))
        self.max = max(self.max, float(x.max()))

    def merge(self, other: RunningStats) -> None:
        """Add another accumulator's samples to this one."""
        if other.n == 0:
            return
        self.n += other.n
        self.max_abs = max(self.max_abs, other.max_abs)
        self.sum_abs += other.sum_abs
        self.sum_sq += other.sum_sq
        self.sum += other.sum
        self.min = min(self.min, other.min)
        self.max = max(self.max, other.max)

    @property
    def rms(self) -> float | None:
        return float(np.sqrt(self.sum_sq / self.n)) if self.n else None

    @property
    def mean(self) -> float | None:
        return self.sum / self.n if self.n else None

    @property
    def mean_abs(self) -> float | None:
        return self.sum_abs / self.n if self.n else None

    @property
    def peak(self) -> float | None:
        """max |x|, None without samples."""
        return self.max_abs if self.n else None

    def summary(self) -> StatsSummary | None:
        """The figures as one typed result, None without samples."""
        if self.n == 0:
            return None
        return StatsSummary(self.max_abs, float(np.sqrt(self.sum_sq / self.n)), self.sum / self.n,
                            self.sum_abs / self.n, self.n)


@dataclass
class RateMax:
    """max |Δx/Δt| over consecutive finite samples (``metrics.mart``)."""

    value: float = -np.inf
    count: int = 0
    _last_t: float | None = None
    _last_x: float = 0.0

    def add(self, t: NDArray[np.float64], x: NDArray[np.float64]) -> None:
        t = np.asarray(t, dtype=np.float64)
        x = np.asarray(x, dtype=np.float64)
        ok = np.isfinite(x)
        t, x = t[ok], x[ok]
        if t.size == 0:
            return
        if self._last_t is not None:
            t = np.concatenate(([self._last_t], t))
            x = np.concatenate(([self._last_x], x))
        if t.size >= 2:
            rate = np.abs(np.diff(x) / np.diff(t))
            self.value = max(self.value, float(rate.max()))
        self.count += int(ok.sum())
        self._last_t, self._last_x = float(t[-1]), float(x[-1])

    def restart(self) -> None:
        """The next samples do not follow the last ones (a new run of a segment): no rate spans the break."""
        self._last_t = None

    @property
    def result(self) -> float | None:
        """None with fewer than two samples."""
        return self.value if self.count >= 2 and np.isfinite(self.value) else None


@dataclass
class WindowRateMax:
    """max |x(t + w) − x(t)| / w (``metrics.mart_window``, pan2013's 0.1 s MART).

    x(t + w) is the first sample at or after t + w − 1 ns. A start sample
    whose partner has not arrived yet is kept (at most ``w`` of samples) and
    evaluated with the next chunk, so chunking does not change the result.
    """

    window_s: float = 0.1
    value: float = -np.inf
    first_t: float | None = None
    last_t: float | None = None
    _tail_t: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    _tail_x: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))

    def add(self, t: NDArray[np.float64], x: NDArray[np.float64]) -> None:
        t = np.asarray(t, dtype=np.float64)
        x = np.asarray(x, dtype=np.float64)
        ok = np.isfinite(x)
        t, x = t[ok], x[ok]
        if t.size == 0:
            return
        if self.first_t is None:
            self.first_t = float(t[0])
        self.last_t = float(t[-1])
        tt = np.concatenate((self._tail_t, t))
        xx = np.concatenate((self._tail_x, x))
        later = np.searchsorted(tt, tt + self.window_s - _TIME_TOL_S, side="left")
        valid = later < tt.size
        n_valid = int(valid.sum())  # valid starts are a prefix: `later` is monotonic
        if n_valid:
            diff = np.abs(xx[later[:n_valid]] - xx[:n_valid])
            self.value = max(self.value, float(diff.max()) / self.window_s)
        self._tail_t, self._tail_x = tt[n_valid:], xx[n_valid:]

    def restart(self) -> None:
        """The next samples do not follow the last ones: no window pairs a sample before the break
        with one after it (the start samples still waiting for a partner are dropped)."""
        self._tail_t, self._tail_x = np.zeros(0), np.zeros(0)

    @property
    def result(self) -> float | None:
        """None when the samples span less than the window."""
        return self.value if np.isfinite(self.value) else None


class Decimator:
    """Keeps every ``stride``-th row of a stream, at most ``capacity`` rows.

    When the kept rows exceed the capacity the stride doubles and every
    other kept row goes, so memory stays bounded however long the stream is
    and the kept rows stay evenly spaced (for plots). Rows are tuples of
    arrays with the same first dimension (t, q, ...).
    """

    def __init__(self, capacity: int = 20000) -> None:
        if capacity < 2:
            raise ValueError("capacity must be at least 2")
        self.capacity = capacity
        self.stride = 1
        self.seen = 0
        self._parts: list[tuple[NDArray[Any], ...]] = []
        self._kept = 0

    def add(self, *columns: NDArray[Any]) -> None:
        n = len(columns[0])
        if n == 0:
            return
        idx = np.arange(self.seen, self.seen + n)
        sel = idx % self.stride == 0
        self._parts.append(tuple(np.asarray(c)[sel] for c in columns) + (idx[sel],))
        self._kept += int(sel.sum())
        self.seen += n
        while self._kept > self.capacity:
            self.stride *= 2
            parts = []
            kept = 0
            for p in self._parts:
                keep = p[-1] % self.stride == 0
                parts.append(tuple(c[keep] for c in p))
                kept += int(keep.sum())
            self._parts = parts
            self._kept = kept

    def columns(self) -> tuple[NDArray[Any], ...]:
        """The kept rows, one array per column (empty arrays if none)."""
        if not self._parts:
            return ()
        ncol = len(self._parts[0]) - 1
        return tuple(np.concatenate([p[k] for p in self._parts]) for k in range(ncol))
