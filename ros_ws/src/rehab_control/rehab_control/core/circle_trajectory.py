"""zhang2011 reference: the foot on a circle, mapped to joint space (docs/papers.md "zhang2011").

x(t) = cx + r cos(2πt/T), y(t) = cy + r sin(2πt/T), with T = 4 s (0.5π rad/s)
and r = 0.1 m. The paper prints y = 0.63 + 0.1 sin(0.5πt), but it also states
the centre is (0.63, 0), and (0.63, 0.63) is 0.89 m from the hip, out of reach
(a1 + a2 = 0.83 m): the centre used here is (0.63, 0) (see docs/papers.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rehab_contracts.params import CheckedSettings, setting
from rehab_contracts.zhang2011_model import DEFAULT_PARAMS as LEG
from rehab_contracts.zhang2011_model import (
    inverse_kinematics_floats,
    planar_jacobian_dot_times_qdot_floats,
    planar_jacobian_floats,
    solve_2x2,
)


@dataclass(frozen=True)
class FootCircle(CheckedSettings):
    """Foot circle of zhang2011: centre (0.63, 0) m, radius 0.1 m, period 4 s.

    The paper prints y = 0.63 + 0.1 sin(0.5πt) but says the centre is
    (0.63, 0); (0.63, 0.63) is out of reach, so center_y = 0 (docs/papers.md).
    Joint references follow the knee-negative IK branch (zhang2011 IK). The
    ``circle_*`` fields are the interpolator's parameters; the link lengths
    come from the robot (default: zhang2011's leg, LegParams).
    """

    center_x: float = setting(0.63, "foot circle centre, horizontal [m] (zhang2011: 0.63)", -5.0, 5.0,
                              name="circle_center_x")
    center_y: float = setting(0.0, "foot circle centre, vertical [m] (zhang2011: 0; the paper misprints 0.63)",
                              -5.0, 5.0, name="circle_center_y")
    radius: float = setting(0.1, "foot circle radius [m] (zhang2011: 0.1)", 0.0, 5.0, name="circle_radius")
    period_s: float = setting(4.0, "foot circle period [s] (zhang2011: 4)", 0.01, 1000.0, name="circle_period_s")
    a1: float = LEG.a1
    a2: float = LEG.a2

    def __post_init__(self) -> None:
        super().__post_init__()
        if not (math.isfinite(self.period_s) and self.period_s > 0.0):
            raise ValueError(f"period_s must be finite and > 0, got {self.period_s}")
        if not (math.isfinite(self.radius) and self.radius >= 0.0):
            raise ValueError(f"radius must be finite and >= 0, got {self.radius}")

    def foot(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Cartesian foot position, velocity, acceleration (each (2,), [x, y]) at time t [s]."""
        return tuple(np.array(p) for p in self._foot(t))

    def _foot(self, t: float) -> tuple[tuple[float, float], tuple[float, float], tuple[float, float]]:
        w = 2.0 * math.pi / self.period_s
        c, s = math.cos(w * t), math.sin(w * t)
        r = self.radius
        return ((self.center_x + r * c, self.center_y + r * s), (-r * w * s, r * w * c),
                (-r * w * w * c, -r * w * w * s))

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Joint reference (q, q̇, q̈), each (2,), at time t [s].

        q = IK(x, y); q̇ = J⁻¹ ẋ; q̈ = J⁻¹ (ẍ − J̇ q̇), with the analytic planar
        Jacobian of the 2-link leg (no finite differences).

        Raises:
            ValueError: if the circle leaves the workspace (IK out of reach).
        """
        return tuple(np.array(x) for x in self.sample_floats(t))

    def sample_floats(self, t: float) -> tuple[list[float], list[float], list[float]]:
        """:meth:`sample` as lists of floats (the reference stream's per-step path)."""
        (x, y), (vx, vy), (ax, ay) = self._foot(t)
        a1, a2 = self.a1, self.a2
        q1, q2 = inverse_kinematics_floats(x, y, a1, a2)
        jac = planar_jacobian_floats(q1, q2, a1, a2)
        w1, w2 = solve_2x2(*jac, vx, vy)
        dx, dy = planar_jacobian_dot_times_qdot_floats(q1, q2, w1, w2, a1, a2)
        return [q1, q2], [w1, w2], list(solve_2x2(*jac, ax - dx, ay - dy))
