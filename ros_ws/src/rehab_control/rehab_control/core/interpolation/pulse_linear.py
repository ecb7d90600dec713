"""Pulse linear interpolation (pan2013 eq. 3), the method under large disturbance.

    θ_ki = θ_lki + sgn(θ_lki − θ_a) δ_k,      δ_k = |θ_k − θ_{k−1}| / n_k

θ_lki is the i-th point of the linear interpolation of segment k (between
via points θ_{k−1} and θ_k), θ_a the actual position, n_k the number of
interpolation points of the segment. The pulse pushes the reference one
linear increment further away from where the limb actually is, in the
direction of the error; it changes sign whenever the limb crosses the linear
path, which is what makes the method's torque "easy-to-volatility" (pan2013
Fig. 7).

n_k: the paper interpolates at its control rate (it gives no other); here
n_k = (segment duration) × ``points_per_s``, default the control rate, so
δ_k is the linear increment per control period. The reported velocity is
the linear segment's (the pulse has no derivative), the acceleration 0.
"""
from __future__ import annotations

import numpy as np

from rehab_control.core.interpolation.linear import linear
from rehab_control.core.interpolation.trajectory import JointTrajectory


class PulseLinear:
    """Eq. 3 on top of :func:`~rehab_control.core.interpolation.linear.linear`."""

    def __init__(self, times: np.ndarray, positions: np.ndarray, points_per_s: float) -> None:
        if not points_per_s > 0:
            raise ValueError("pulse linear needs a positive number of interpolation points per second")
        self.times = np.asarray(times, dtype=float)
        self.base: JointTrajectory = linear(self.times, positions)
        durations = np.diff(self.times)
        n_k = np.maximum(1.0, np.round(durations * points_per_s))
        #: δ_k per segment and joint, shape (K-1, n)
        self.delta = np.abs(np.diff(np.asarray(positions, dtype=float), axis=0)) / n_k[:, None]

    @property
    def duration_s(self) -> float:
        return self.base.duration_s

    def segment(self, t: np.ndarray) -> np.ndarray:
        """Index of the segment of each plan time (the last one at and after the end)."""
        return np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, self.times.size - 2)

    def delta_at(self, t: np.ndarray) -> np.ndarray:
        """δ_k of the segment each time is in, shape (N, n)."""
        return self.delta[self.segment(np.atleast_1d(np.asarray(t, dtype=float)))]

    def evaluate(self, t: np.ndarray):
        """The linear points (no actual position known): θ_lki, for plan checks."""
        return self.base.evaluate(t)

    @staticmethod
    def pulse(q_linear: np.ndarray, delta: np.ndarray, q_actual: np.ndarray | None) -> np.ndarray:
        """θ_lki + sgn(θ_lki − θ_a) δ_k (θ_lki when the actual position is unknown)."""
        if q_actual is None:
            return q_linear
        return np.array(PulseLinear.pulse_floats(np.asarray(q_linear, dtype=float).tolist(),
                                                 np.asarray(delta, dtype=float).tolist(),
                                                 np.asarray(q_actual, dtype=float).tolist()))

    @staticmethod
    def pulse_floats(q_linear: list[float], delta: list[float], q_actual: list[float] | None) -> list[float]:
        """:meth:`pulse` on lists of floats (a new list)."""
        if q_actual is None:
            return list(q_linear)
        out = []
        for ql, d, qa in zip(q_linear, delta, q_actual, strict=True):
            e = ql - qa
            out.append(ql + ((e > 0.0) - (e < 0.0)) * d)   # sgn(e) δ, sgn(0) = 0
        return out
