"""Closed-form model of the zhang2011 two-link lower limb (docs/papers.md "zhang2011").

Used as the test oracle for the Pinocchio model and by the zhang2011
controller and voluntary-force estimator.

Conventions: q1 = hip angle from the horizontal (0 = thigh forward along +x,
positive lifts the knee toward +z); q2 = knee angle relative to the thigh
(0 = straight, negative = flexed). The foot position (x, y) has x forward and
y vertical (= world z). SI units, radians.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class LegParams:
    """zhang2011 plant parameters: masses [kg], link lengths [m], gravity [m/s^2]."""

    m1: float = 15.2
    m2: float = 12.51
    a1: float = 0.42
    a2: float = 0.41
    g: float = 9.81

    @property
    def alpha(self) -> float:
        """α = (m1/3 + m2) a1² + m2 a2²/3 (zhang2011 M0)."""
        return (self.m1 / 3.0 + self.m2) * self.a1**2 + self.m2 * self.a2**2 / 3.0

    @property
    def beta(self) -> float:
        """β = m2 a2²/3 (zhang2011 M0)."""
        return self.m2 * self.a2**2 / 3.0

    @property
    def eta(self) -> float:
        """η = m2 a1 a2 / 2 (zhang2011 M0, V0)."""
        return self.m2 * self.a1 * self.a2 / 2.0


DEFAULT_PARAMS = LegParams()


def mass_matrix_m0(q: np.ndarray, p: LegParams = DEFAULT_PARAMS) -> np.ndarray:
    """Nominal inertia matrix M0(q) = [[α + 2η cos q2, β + η cos q2], [β + η cos q2, β]]."""
    c2 = math.cos(float(q[1]))
    m12 = p.beta + p.eta * c2
    return np.array([[p.alpha + 2.0 * p.eta * c2, m12], [m12, p.beta]])


def coriolis_matrix_v0(q: np.ndarray, qdot: np.ndarray, p: LegParams = DEFAULT_PARAMS) -> np.ndarray:
    """Nominal Coriolis matrix V0(q, q̇) = [[-η s2 q̇2, -η s2 (q̇1 + q̇2)], [η s2 q̇1, 0]]."""
    es2 = p.eta * math.sin(float(q[1]))
    qd1, qd2 = float(qdot[0]), float(qdot[1])
    return np.array([[-es2 * qd2, -es2 * (qd1 + qd2)], [es2 * qd1, 0.0]])


def gravity_g0(q: np.ndarray, p: LegParams = DEFAULT_PARAMS) -> np.ndarray:
    """Nominal gravity torque G0(q).

    G0 = [(m1/2 + m2) g a1 cos q1 + m2 g a2/2 cos(q1+q2),  m2 g a2/2 cos(q1+q2)].
    """
    q1, q2 = float(q[0]), float(q[1])
    g2 = p.m2 * p.g * p.a2 / 2.0 * math.cos(q1 + q2)
    return np.array([(p.m1 / 2.0 + p.m2) * p.g * p.a1 * math.cos(q1) + g2, g2])


def forward_kinematics(q: np.ndarray, a1: float, a2: float) -> tuple[float, float]:
    """Foot position (x, y) = (a1 cos q1 + a2 cos(q1+q2), a1 sin q1 + a2 sin(q1+q2)); y = world z."""
    q1, q12 = float(q[0]), float(q[0]) + float(q[1])
    return (a1 * math.cos(q1) + a2 * math.cos(q12), a1 * math.sin(q1) + a2 * math.sin(q12))


def inverse_kinematics(x: float, y: float, a1: float, a2: float) -> np.ndarray:
    """Joint angles [q1, q2] placing the foot at (x, y), knee-negative branch (docs/papers.md).

    q2 = -acos((x² + y² - a1² - a2²) / (2 a1 a2)),
    q1 = asin(y / r) - atan(a2 sin q2 / (a1 + a2 cos q2)),  r = √(x² + y²).

    Implemented with ``atan2(y, x)`` and ``atan2(a2 sin q2, a1 + a2 cos q2)``,
    which equal the paper's asin/atan for x ≥ 0 and a1 + a2 cos q2 > 0 (always
    true for zhang2011, a1 > a2) and stay correct outside that domain.
    q1 is wrapped to (-π, π].

    Raises:
        ValueError: if (x, y) is outside the annulus |a1 - a2| ≤ r ≤ a1 + a2.
    """
    return np.array(inverse_kinematics_floats(x, y, a1, a2))


def inverse_kinematics_floats(x: float, y: float, a1: float, a2: float) -> tuple[float, float]:
    """:func:`inverse_kinematics` as a pair of floats (the reference stream's per-step path)."""
    r2 = x * x + y * y
    c2 = (r2 - a1 * a1 - a2 * a2) / (2.0 * a1 * a2)
    tol = 1e-12
    if not math.isfinite(c2) or c2 > 1.0 + tol or c2 < -1.0 - tol:
        raise ValueError(
            f"foot target ({x:.4f}, {y:.4f}) m is out of reach: distance from the hip "
            f"{math.sqrt(r2):.4f} m, reachable range [{abs(a1 - a2):.4f}, {a1 + a2:.4f}] m"
        )
    q2 = -math.acos(min(1.0, max(-1.0, c2)))
    q1 = math.atan2(y, x) - math.atan2(a2 * math.sin(q2), a1 + a2 * math.cos(q2))
    q1 = math.atan2(math.sin(q1), math.cos(q1))
    return q1, q2


def planar_jacobian(q: np.ndarray, a1: float, a2: float) -> np.ndarray:
    """Analytic foot Jacobian ∂(x, y)/∂(q1, q2) (2, 2).

    J = [[-a1 s1 - a2 s12, -a2 s12], [a1 c1 + a2 c12, a2 c12]].
    """
    j00, j01, j10, j11 = planar_jacobian_floats(float(q[0]), float(q[1]), a1, a2)
    return np.array([[j00, j01], [j10, j11]])


def planar_jacobian_floats(q1: float, q2: float, a1: float, a2: float) -> tuple[float, float, float, float]:
    """:func:`planar_jacobian` as (J00, J01, J10, J11) floats."""
    q12 = q1 + q2
    s1, c1, s12, c12 = math.sin(q1), math.cos(q1), math.sin(q12), math.cos(q12)
    return -a1 * s1 - a2 * s12, -a2 * s12, a1 * c1 + a2 * c12, a2 * c12


def solve_2x2(m00: float, m01: float, m10: float, m11: float, y0: float, y1: float) -> tuple[float, float]:
    """x solving [[m00, m01], [m10, m11]] x = y, by Cramer's rule.

    The 2-link leg's systems (its Jacobian J or Jᵀ) in plain floats: a
    LAPACK call costs ten times the arithmetic at 1 kHz.

    Raises:
        ValueError: if the matrix is singular (det = 0), as LAPACK's solve does.
    """
    det = m00 * m11 - m01 * m10
    if det == 0.0:
        raise ValueError("singular 2x2 system")
    return (m11 * y0 - m01 * y1) / det, (m00 * y1 - m10 * y0) / det


def planar_jacobian_dot_times_qdot(
    q: np.ndarray, qdot: np.ndarray, a1: float, a2: float
) -> np.ndarray:
    """Analytic acceleration drift J̇ q̇ (2,) of the foot, so that ẍ = J q̈ + J̇ q̇.

    J̇ q̇ = [-a1 c1 q̇1² - a2 c12 (q̇1+q̇2)², -a1 s1 q̇1² - a2 s12 (q̇1+q̇2)²].
    """
    return np.array(planar_jacobian_dot_times_qdot_floats(float(q[0]), float(q[1]), float(qdot[0]), float(qdot[1]),
                                                          a1, a2))


def planar_jacobian_dot_times_qdot_floats(q1: float, q2: float, w1: float, w2: float, a1: float,
                                          a2: float) -> tuple[float, float]:
    """:func:`planar_jacobian_dot_times_qdot` as a pair of floats."""
    q12, w12 = q1 + q2, w1 + w2
    return (-a1 * math.cos(q1) * w1 * w1 - a2 * math.cos(q12) * w12 * w12,
            -a1 * math.sin(q1) * w1 * w1 - a2 * math.sin(q12) * w12 * w12)


def static_pedal_force(
    q: np.ndarray, a1: float, a2: float, m_thigh: float, m_crus: float, g: float
) -> float:
    """Pedal force [N] of the passive leg at rest, zhang2011 eq. 6.

    Fs = [(m_t/2 + m_c) g a1 cos q1 + (m_c/2) g a2 cos(q1+q2)] / [a1 cos q1 + a2 cos(q1+q2)],

    i.e. the vertical foot force whose hip moment balances the leg's weight
    (the numerator is G0's first row, the denominator the foot's x). The paper
    does not give m_t and m_c (thigh and crus masses): callers default them to
    m1 = 15.2 kg and m2 = 12.51 kg (docs/papers.md).

    Raises:
        ValueError: if the foot is (numerically) vertically above/below the hip
            (a1 cos q1 + a2 cos(q1+q2) ≈ 0), where eq. 6 is undefined.
    """
    q1, q12 = float(q[0]), float(q[0]) + float(q[1])
    den = a1 * math.cos(q1) + a2 * math.cos(q12)
    if abs(den) < 1e-9:
        raise ValueError(
            f"eq. 6 static pedal force undefined at q = {list(map(float, q))}: "
            "the foot is vertically in line with the hip"
        )
    num = (m_thigh / 2.0 + m_crus) * g * a1 * math.cos(q1) + (m_crus / 2.0) * g * a2 * math.cos(q12)
    return num / den
