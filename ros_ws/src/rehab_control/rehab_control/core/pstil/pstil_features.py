"""Sliding features of the tracking errors, pan2013 eq. 1.

    δ_k = sqrt( Σ_{i=1..n} (x̄_k − x_{k−i})² / (n − 1) ),   x̄_k = (1/n) Σ_{i=1..n} x_{k−i}

a sliding standard deviation over the n samples *before* step k (the paper
calls it a sliding MSE; PAPERS.md), applied per joint to the position and
velocity tracking errors; and f(e_max, e_min) of eq. 2, taken as the range
e_max − e_min of the position error over the same window (the paper does not
define f; the range is the natural reading, PAPERS.md). pan2013: n = 10.
Until n samples are in, every feature is 0.
"""
from __future__ import annotations

import numpy as np


class SlidingFeatures:
    """Ring buffers of the last n position and velocity errors per joint.

    One buffer holds both, side by side (row = sample, columns = e_p of each
    joint, then e_v of each joint); ``ep`` and ``ev`` are views of its halves."""

    def __init__(self, n_joints: int, window: int = 10) -> None:
        if window < 2:
            raise ValueError("the eq. 1 window needs n >= 2 samples")
        self.window = int(window)
        self.errors = np.zeros((self.window, 2 * n_joints))
        self.ep = self.errors[:, :n_joints]
        self.ev = self.errors[:, n_joints:]
        self.count = 0

    def push(self, e_position: np.ndarray, e_velocity: np.ndarray) -> None:
        """Add the errors of one step."""
        i = self.count % self.window
        self.ep[i] = e_position
        self.ev[i] = e_velocity
        self.count += 1

    @property
    def full(self) -> bool:
        return self.count >= self.window

    def features(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(f_ep, f_ev, range of e_p) over the window, each per joint; zeros until full."""
        if not self.full:
            z = np.zeros(self.ep.shape[1])
            return z, z.copy(), z.copy()
        # np.std(errors, axis=0, ddof=1) spelled out (the same reductions in
        # the same order, so the same bits, without its per-call overhead)
        both = self.errors
        dev = both - np.add.reduce(both, axis=0, keepdims=True) / self.window
        std = np.sqrt(np.add.reduce(dev * dev, axis=0) / (self.window - 1))
        n = self.ep.shape[1]
        return std[:n], std[n:], self.ep.max(axis=0) - self.ep.min(axis=0)


def sliding_std(x: np.ndarray, n: int = 10) -> np.ndarray:
    """Eq. 1 over a whole series (vectorised): out[k] uses x[k-n .. k-1]; 0 for k < n."""
    x = np.asarray(x, dtype=float)
    out = np.zeros_like(x)
    if x.shape[0] <= n:
        return out
    w = np.lib.stride_tricks.sliding_window_view(x, n, axis=0)  # (N-n+1, ..., n)
    out[n:] = np.std(w, axis=-1, ddof=1)[:-1]
    return out
