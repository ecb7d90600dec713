"""A joint trajectory as one piecewise polynomial per joint (scipy PPoly).

Every interpolation method of this package builds one: position, velocity
and acceleration are the polynomial and its first two derivatives, so the
continuity each method promises is that of its pieces. Outside [0, T] the
trajectory holds its end points at rest.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import PPoly


@dataclass
class JointTrajectory:
    """``polys[j]`` is joint j's position over the plan time [0, duration_s]."""

    polys: list[PPoly]
    duration_s: float

    def __post_init__(self) -> None:
        self._d1 = [p.derivative(1) for p in self.polys]
        self._d2 = [p.derivative(2) if p.c.shape[0] > 2 else None for p in self.polys]

    @property
    def n(self) -> int:
        return len(self.polys)

    def evaluate(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, q̇, q̈) at plan times ``t`` (shape (N,) -> each (N, n)); clamped to [0, T] at rest."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        tc = np.clip(t, 0.0, self.duration_s)
        inside = ((t >= 0.0) & (t <= self.duration_s))[:, None]
        q = np.stack([p(tc) for p in self.polys], axis=1)
        qd = np.stack([d(tc) for d in self._d1], axis=1) * inside
        qdd = np.stack([np.zeros_like(tc) if d is None else d(tc) for d in self._d2], axis=1) * inside
        # At exactly T the velocity of a method that ends at rest is 0 already;
        # the last sample of linear keeps its segment's slope, as a real
        # linear interpolator does until the period after its end.
        return q, qd, qdd


def ppoly_from_pieces(breaks: list[float], pieces: list[list[float]]) -> PPoly:
    """A PPoly from pieces given lowest order first (c0 + c1 τ + c2 τ² …, τ from
    the piece's start); zero-length pieces are dropped."""
    deg = max(len(c) for c in pieces) - 1
    keep = [i for i in range(len(pieces)) if breaks[i + 1] - breaks[i] > 1e-12]
    x = [breaks[keep[0]]] + [breaks[i + 1] for i in keep]
    c = np.zeros((deg + 1, len(keep)))
    for col, i in enumerate(keep):
        coeffs = list(pieces[i]) + [0.0] * (deg + 1 - len(pieces[i]))
        c[:, col] = coeffs[::-1]
    return PPoly(c, np.asarray(x, dtype=float))
