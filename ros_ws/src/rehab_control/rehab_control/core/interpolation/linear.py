"""Linear interpolation through via points (pan2013's method under small
disturbance, its ref. [8]).

θ(t) = θ_j + (θ_{j+1} − θ_j)(t − T_j)/(T_{j+1} − T_j) on segment j: the
position is continuous, the velocity is constant on each segment and jumps
at every via point (and at the start and end, from and to rest); the
acceleration is zero between via points (the impulses at the via points are
not representable and are reported as 0).
"""
from __future__ import annotations

import numpy as np
from scipy.interpolate import PPoly

from rehab_control.core.interpolation.trajectory import JointTrajectory


def linear(times: np.ndarray, positions: np.ndarray) -> JointTrajectory:
    """Piecewise-linear trajectory of every joint through the via points."""
    times = np.asarray(times, dtype=float)
    positions = np.asarray(positions, dtype=float)
    slopes = np.diff(positions, axis=0) / np.diff(times)[:, None]
    polys = [PPoly(np.vstack((slopes[:, j], positions[:-1, j])), times) for j in range(positions.shape[1])]
    return JointTrajectory(polys, float(times[-1] - times[0]))
