"""A piecewise-constant signal known at its change points (plain numpy).

Used to label samples with the state of a sparse or latched stream at their
time: the exercise mode in force, the PSTIL disturbance level, the safety
state. Only change points are kept, so memory grows with the number of
changes, not with the stream's rate.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["StepFunction"]


class StepFunction:
    """Value of the last point at or before a time; ``default`` before the first."""

    def __init__(self, default: int = -1) -> None:
        self.default = default
        self._t = np.zeros(0, dtype=np.int64)
        self._v = np.zeros(0, dtype=np.int64)
        self.points = 0

    def __bool__(self) -> bool:
        return self.points > 0

    def add(self, t_ns: NDArray[np.int64], values: NDArray[np.int64]) -> None:
        """Add points (any order; equal times keep their arrival order)."""
        t_ns = np.asarray(t_ns, dtype=np.int64)
        values = np.asarray(values, dtype=np.int64)
        if t_ns.size == 0:
            return
        self.points += int(t_ns.size)
        t = np.concatenate((self._t, t_ns))
        v = np.concatenate((self._v, values))
        order = np.argsort(t, kind="stable")
        t, v = t[order], v[order]
        # keep the last point of equal times, then only the changes
        last_of_time = np.ones(t.size, dtype=bool)
        last_of_time[:-1] = t[1:] != t[:-1]
        t, v = t[last_of_time], v[last_of_time]
        change = np.ones(t.size, dtype=bool)
        change[1:] = v[1:] != v[:-1]
        self._t, self._v = t[change], v[change]

    def at(self, t_ns: NDArray[np.int64]) -> NDArray[np.int64]:
        """The value at each time of ``t_ns``."""
        t_ns = np.asarray(t_ns, dtype=np.int64)
        if self._t.size == 0:
            return np.full(t_ns.shape, self.default, dtype=np.int64)
        i = np.searchsorted(self._t, t_ns, side="right") - 1
        out = self._v[np.maximum(i, 0)]
        return np.where(i >= 0, out, self.default)

    def prune(self, before_ns: int) -> None:
        """Forget change points that no time at or after ``before_ns`` needs."""
        i = int(np.searchsorted(self._t, before_ns, side="right")) - 1
        if i > 0:
            self._t, self._v = self._t[i:], self._v[i:]

    def changes(self) -> list[tuple[int, int]]:
        """The kept change points as (t_ns, value)."""
        return [(int(t), int(v)) for t, v in zip(self._t, self._v, strict=False)]
