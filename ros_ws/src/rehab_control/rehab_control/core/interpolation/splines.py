"""Cubic and quintic splines through via points, as ROS users know them from
ros2_control's joint_trajectory_controller.

- cubic: when the plan's waypoints carry velocities, a cubic Hermite per
  segment through positions and velocities (C¹, what the JTC does with
  positions + velocities); otherwise the clamped cubic spline (zero velocity
  at both ends, C²: position, velocity and acceleration continuous).
- quintic: a quintic per segment through positions, velocities and
  accelerations (C², the JTC's positions + velocities + accelerations). When
  the waypoints carry none, velocities and accelerations are zero at the ends;
  at an interior via point the velocity is the mean of the adjacent segment
  slopes, or 0 where the motion reverses (the usual heuristic, Craig §7.3),
  and the acceleration 0.

Splines can overshoot their via points: the plan check samples them against
the joint limits.
"""
from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicHermiteSpline, CubicSpline, PPoly

from rehab_control.core.interpolation.trajectory import JointTrajectory


def cubic(times: np.ndarray, positions: np.ndarray, velocities: np.ndarray | None = None) -> JointTrajectory:
    times = np.asarray(times, dtype=float)
    positions = np.asarray(positions, dtype=float)
    polys = []
    for j in range(positions.shape[1]):
        if velocities is not None:
            polys.append(CubicHermiteSpline(times, positions[:, j], np.asarray(velocities)[:, j]))
        else:
            polys.append(CubicSpline(times, positions[:, j], bc_type="clamped"))
    return JointTrajectory(polys, float(times[-1] - times[0]))


def heuristic_velocities(times: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """0 at the ends and where the motion reverses, else the mean of the slopes."""
    slopes = np.diff(positions, axis=0) / np.diff(times)[:, None]
    v = np.zeros_like(positions)
    inner = 0.5 * (slopes[:-1] + slopes[1:])
    same = np.sign(slopes[:-1]) * np.sign(slopes[1:]) > 0
    v[1:-1] = np.where(same, inner, 0.0)
    return v


def quintic_coefficients(h: float, p0, v0, a0, p1, v1, a1) -> list:
    """c0..c5 of the quintic c0 + c1 τ + … + c5 τ⁵ on [0, h] with the given end
    position, velocity and acceleration (the 3×3 system for c3, c4, c5)."""
    c0, c1, c2 = p0, v0, 0.5 * a0
    m = np.array([[h ** 3, h ** 4, h ** 5], [3 * h ** 2, 4 * h ** 3, 5 * h ** 4], [6 * h, 12 * h ** 2, 20 * h ** 3]])
    rhs = np.array([p1 - (c0 + c1 * h + c2 * h * h), v1 - (c1 + 2 * c2 * h), a1 - 2 * c2])
    c3, c4, c5 = np.linalg.solve(m, rhs)
    return [c0, c1, c2, c3, c4, c5]


def quintic(times: np.ndarray, positions: np.ndarray, velocities: np.ndarray | None = None,
            accelerations: np.ndarray | None = None) -> JointTrajectory:
    times = np.asarray(times, dtype=float)
    positions = np.asarray(positions, dtype=float)
    v = heuristic_velocities(times, positions) if velocities is None else np.asarray(velocities, dtype=float)
    a = np.zeros_like(positions) if accelerations is None else np.asarray(accelerations, dtype=float)
    h = np.diff(times)
    polys = []
    for j in range(positions.shape[1]):
        c = np.array([quintic_coefficients(h[i], positions[i, j], v[i, j], a[i, j], positions[i + 1, j],
                                           v[i + 1, j], a[i + 1, j]) for i in range(h.size)]).T
        polys.append(PPoly(c[::-1], times))
    return JointTrajectory(polys, float(times[-1] - times[0]))
