"""Sliding features of the tracking errors, pan2013 eq. 1.

    δ_k = sqrt( Σ_{i=1..n} (x̄_k − x_{k−i})² / (n − 1) ),   x̄_k = (1/n) Σ_{i=1..n} x_{k−i}

a sliding standard deviation over the n samples *before* step k (the paper
calls it a sliding MSE; docs/papers.md), applied per joint to the position and
velocity tracking errors; and f(e_max, e_min) of eq. 2, taken as the range
e_max − e_min of the position error over the same window (the paper does not
define f; the range is the natural reading, docs/papers.md). pan2013: n = 10.
Until n samples are in, every feature is 0.
"""
from __future__ import annotations

import math

import numpy as np


class SlidingFeatures:
    """Ring buffers of the last n position and velocity errors per joint.

    Plain floats: a buffer row per sample slot, the e_p of each joint then the
    e_v of each joint (``ep`` and ``ev`` give them as arrays)."""

    def __init__(self, n_joints: int, window: int = 10) -> None:
        if window < 2:
            raise ValueError("the eq. 1 window needs n >= 2 samples")
        self.window = int(window)
        self.n = int(n_joints)
        self._rows = [[0.0] * (2 * self.n) for _ in range(self.window)]
        self.count = 0

    @property
    def ep(self) -> np.ndarray:
        return np.array(self._rows)[:, :self.n]

    @property
    def ev(self) -> np.ndarray:
        return np.array(self._rows)[:, self.n:]

    def push(self, e_position: np.ndarray, e_velocity: np.ndarray) -> None:
        """Add the errors of one step."""
        self._rows[self.count % self.window] = (np.asarray(e_position, dtype=float).tolist()
                                                + np.asarray(e_velocity, dtype=float).tolist())
        self.count += 1

    @property
    def full(self) -> bool:
        return self.count >= self.window

    def features(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(f_ep, f_ev, range of e_p) over the window, each per joint; zeros until full."""
        return tuple(np.array(f) for f in self.feature_floats())

    def feature_floats(self) -> tuple[list[float], list[float], list[float]]:
        """:meth:`features` as lists of floats.

        Eq. 1 is np.std(rows, axis=0, ddof=1) spelled out: the sums run over
        the buffer's rows in storage order, as numpy's reduction along axis 0
        does, so the result is the same to the last bit."""
        n = self.n
        if not self.full:
            return [0.0] * n, [0.0] * n, [0.0] * n
        rows, w = self._rows, self.window
        std = []
        for col in range(2 * n):
            total = 0.0
            for row in rows:
                total += row[col]
            mean = total / w
            squares = 0.0
            for row in rows:
                d = row[col] - mean
                squares += d * d
            std.append(math.sqrt(squares / (w - 1)))
        ranges = []
        for col in range(n):
            values = [row[col] for row in rows]
            ranges.append(max(values) - min(values))
        return std[:n], std[n:], ranges


def sliding_std(x: np.ndarray, n: int = 10) -> np.ndarray:
    """Eq. 1 over a whole series (vectorised): out[k] uses x[k-n .. k-1]; 0 for k < n."""
    x = np.asarray(x, dtype=float)
    out = np.zeros_like(x)
    if x.shape[0] <= n:
        return out
    w = np.lib.stride_tricks.sliding_window_view(x, n, axis=0)  # (N-n+1, ..., n)
    out[n:] = np.std(w, axis=-1, ddof=1)[:-1]
    return out
