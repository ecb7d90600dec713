"""Keeps every reference inside the robot's range and step ceiling.

pehlivan2013 eq. 11: the reduced model of the wrist is valid only while
consecutive desired samples differ by at most a radius r, i.e. a ceiling on
the reference's step per control period. We apply that ceiling (per joint)
together with the joint limits to every reference an interpolator emits.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rehab_contracts.params import CheckedSettings, setting


@dataclass(frozen=True)
class GuardSettings(CheckedSettings):
    """What bounds every reference: the joint limits less a margin, and a step
    ceiling per period (pehlivan2013 eq. 11) from a maximum speed."""

    max_velocity: tuple[float, ...] = setting(
        (0.0,), "maximum reference speed per joint [rad/s] = max step per period * rate (pehlivan2013 eq. 11); "
        "[0] = the URDF's velocity limits")
    limit_margin_rad: float = setting(0.0, "keep references this far inside the joint limits [rad]", 0.0, 1.0)

    def guard(self, model, dt: float) -> ReferenceGuard:
        """The guard of `model` at period `dt`."""
        vmax = list(self.max_velocity)
        vmax = np.asarray(model.velocity_limit if (len(vmax) == 1 and vmax[0] == 0) else vmax, dtype=float)
        m = self.limit_margin_rad
        return ReferenceGuard(model.lower + m, model.upper - m, vmax * dt)


@dataclass
class ReferenceGuard:
    lower: np.ndarray             # [rad]
    upper: np.ndarray             # [rad]
    max_step: np.ndarray          # per period [rad]
    clamps: int = 0               # samples clamped so far
    last: list[float] | None = field(default=None)   # the last sample's positions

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
        q, qd, qdd, clamped = self.apply_floats(*[np.asarray(a, dtype=float).tolist() for a in (q, qd, qdd)])
        return np.array(q), np.array(qd), np.array(qdd), clamped

    def apply_floats(self, q: list[float], qd: list[float], qdd: list[float]) -> tuple[
            list[float], list[float], list[float], bool]:
        """:meth:`apply` on lists of floats (new lists; the streams' per-step path)."""
        # joint by joint: np.clip to the limits, then to last ± max_step (a NaN stays NaN)
        lo, hi, step, last = self.lower.tolist(), self.upper.tolist(), self.max_step.tolist(), self.last
        target, clamped = [], False
        for j in range(len(q)):
            x = lo[j] if q[j] < lo[j] else hi[j] if q[j] > hi[j] else q[j]
            if last is not None:
                low, high = last[j] - step[j], last[j] + step[j]
                x = low if x < low else high if x > high else x
            if x != q[j]:
                clamped = True
            target.append(x)
        if clamped:
            self.clamps += 1
            hit = [target[j] != q[j] for j in range(len(q))]
            q = target
            qd = [0.0 if hit[j] else qd[j] for j in range(len(q))]
            qdd = [0.0 if hit[j] else qdd[j] for j in range(len(q))]
        else:
            q, qd, qdd = target, list(qd), list(qdd)
        self.last = q
        return q, qd, qdd, clamped

    def reset(self) -> None:
        self.last = None
