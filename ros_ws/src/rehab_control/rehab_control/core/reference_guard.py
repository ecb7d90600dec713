"""Keeps every reference inside the robot's range and step ceiling.

pehlivan2013 eq. 11: the reduced model of the wrist is valid only while
consecutive desired samples differ by at most a radius r, i.e. a ceiling on
the reference's step per control period. We apply that ceiling (per joint)
together with the joint limits to every reference an interpolator emits.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class ReferenceGuard:
    lower: np.ndarray             # [rad]
    upper: np.ndarray             # [rad]
    max_step: np.ndarray          # per period [rad]
    clamps: int = 0               # samples clamped so far
    last: np.ndarray | None = field(default=None)

    def __post_init__(self) -> None:
        self.lower = np.asarray(self.lower, dtype=float)
        self.upper = np.asarray(self.upper, dtype=float)
        self.max_step = np.broadcast_to(np.asarray(self.max_step, dtype=float), self.lower.shape).copy()
        if np.any(self.lower > self.upper):
            raise ValueError("reference guard: a lower limit is above its upper limit")
        if np.any(self.max_step <= 0):
            raise ValueError("reference guard: the maximum step per period must be positive")

    def check_positions(self, q: np.ndarray) -> str | None:
        """Reason why a plan point is outside the range, or None."""
        q = np.asarray(q, dtype=float)
        bad = np.flatnonzero((q < self.lower - 1e-12) | (q > self.upper + 1e-12))
        if bad.size:
            return (f"position(s) {np.round(q[bad], 4).tolist()} rad of joint(s) {bad.tolist()} outside "
                    f"[{np.round(self.lower[bad], 4).tolist()}, {np.round(self.upper[bad], 4).tolist()}]")
        return None

    def apply(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
        """Clamp one sample; returns (q, qd, qdd, clamped). A clamped joint gets
        zero desired acceleration and the velocity implied by the clamp.
        The arrays returned are new (the inputs are not changed)."""
        # joint by joint in floats: np.clip to the limits, then to last ± max_step (a NaN stays NaN)
        qs = np.asarray(q, dtype=float).tolist()
        joints = range(len(qs))
        lo, hi = self.lower.tolist(), self.upper.tolist()
        target = [lo[j] if qs[j] < lo[j] else hi[j] if qs[j] > hi[j] else qs[j] for j in joints]
        if self.last is not None:
            last, step = self.last.tolist(), self.max_step.tolist()
            low, high = [last[j] - step[j] for j in joints], [last[j] + step[j] for j in joints]
            target = [low[j] if target[j] < low[j] else high[j] if target[j] > high[j] else target[j] for j in joints]
        hit = [target[j] != qs[j] for j in joints]
        q = np.array(target if any(hit) else qs)
        qd = np.array(qd, dtype=float)
        qdd = np.array(qdd, dtype=float)
        clamped = any(hit)
        if clamped:
            self.clamps += 1
            qd[hit] = 0.0
            qdd[hit] = 0.0
        self.last = q
        return q, qd, qdd, clamped

    def reset(self) -> None:
        self.last = None
