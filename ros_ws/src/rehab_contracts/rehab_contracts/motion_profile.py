"""Point-to-point motion at a set speed: linear segments with parabolic blends
(LSPB, trapezoidal velocity; Spong et al. pp. 192-198), chained through via
points with dwells. Used by the simulated patient and therapist (the motion
they intend) and by the HMI (the passive exercise's reference).
"""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Segment:
    t0: float
    q0: float
    q1: float
    vmax: float
    amax: float
    dwell: float = 0.0   # hold q1 this long after arriving

    @property
    def blend(self) -> float:
        d = abs(self.q1 - self.q0)
        tb = self.vmax / self.amax
        return min(tb, math.sqrt(d / self.amax)) if d > 0 else 0.0

    @property
    def move_time(self) -> float:
        d = abs(self.q1 - self.q0)
        if d == 0:
            return 0.0
        tb = self.blend
        v = self.amax * tb
        return 2 * tb + (d - self.amax * tb * tb) / v

    @property
    def t1(self) -> float:
        return self.t0 + self.move_time + self.dwell

    def sample(self, t: float) -> tuple[float, float, float]:
        """(q, q̇, q̈) at absolute time t (clamped to the segment)."""
        d = self.q1 - self.q0
        s = 1.0 if d >= 0 else -1.0
        tau = t - self.t0
        T = self.move_time
        if tau <= 0 or T == 0:
            return (self.q0 if tau <= 0 else self.q1), 0.0, 0.0
        if tau >= T:
            return self.q1, 0.0, 0.0
        tb, a = self.blend, self.amax
        v = a * tb
        if tau < tb:
            return self.q0 + s * 0.5 * a * tau * tau, s * a * tau, s * a
        if tau > T - tb:
            r = T - tau
            return self.q1 - s * 0.5 * a * r * r, s * a * r, -s * a
        return self.q0 + s * (0.5 * a * tb * tb + v * (tau - tb)), s * v, 0.0


class Path:
    """Segments one after the other through `points` (q0 -> q1 -> ...)."""

    def __init__(self, points: list[float], vmax: float, amax: float, dwell: float = 0.0, t0: float = 0.0) -> None:
        if vmax <= 0 or amax <= 0:
            raise ValueError("speed and acceleration must be positive")
        self.segments: list[Segment] = []
        t = t0
        for a, b in zip(points[:-1], points[1:], strict=False):
            seg = Segment(t, float(a), float(b), vmax, amax, dwell)
            self.segments.append(seg)
            t = seg.t1
        self.points = [float(p) for p in points]
        self.t_end = t

    def sample(self, t: float) -> tuple[float, float, float]:
        for seg in self.segments:
            if t < seg.t1:
                return seg.sample(t)
        return (self.points[-1], 0.0, 0.0)

    def segment_index(self, t: float) -> int:
        for i, seg in enumerate(self.segments):
            if t < seg.t1:
                return i
        return len(self.segments)
