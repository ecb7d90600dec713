"""Fixed-step integrators for the plant state (q, v) under a held torque.

The controller's command is applied with a zero-order hold: τ is constant over
the whole period dt, as a digital controller's DAC holds it. Both steppers take
``accel_fn(q, v, tau) -> q̈`` (e.g. :meth:`RealPlant.acceleration`) and assume a
Euclidean configuration (revolute/prismatic joints, q̇ = v).

Choice: classical RK4 is the default. Its local error is O(dt^5) (global
O(dt^4)), at 4 dynamics evaluations per step; at 1 kHz that is 4 ABA-sized
calls per 1 ms step, affordable in Python and accurate enough that the
integration error is far below the tracking errors of PAPERS.md (|e| < 5 mrad
for zhang2011). Semi-implicit (symplectic) Euler, 1 evaluation per step, local
error O(dt^2), is provided for speed comparisons; its energy error stays
bounded over long runs (explicit Euler's grows without bound) but is O(dt) in
size, far larger than RK4's.
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np

AccelFn = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def rk4_step(
    accel_fn: AccelFn, q: np.ndarray, v: np.ndarray, tau: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """One classical RK4 step of q̇ = v, v̇ = accel_fn(q, v, τ), τ held over dt.

    The stage arithmetic runs on Python floats, joint by joint (for the few
    joints of these robots a numpy operation costs ten times the arithmetic);
    each operation is the one the array form q + (h/2) k1q, ... would do, in
    the same order, so the result is the same to the last bit. ``accel_fn``
    gets and returns arrays.
    """
    tau = np.asarray(tau, dtype=float)
    q0 = np.asarray(q, dtype=float).tolist()
    v1 = np.asarray(v, dtype=float).tolist()
    h = float(dt)
    half, sixth = 0.5 * h, h / 6.0
    # k_iq = v_i (q̇ = v), k_iv = accel_fn at stage i
    a1 = accel_fn(np.array(q0), np.array(v1), tau).tolist()
    v2 = [v + half * a for v, a in zip(v1, a1, strict=True)]
    q2 = [q + half * v for q, v in zip(q0, v1, strict=True)]
    a2 = accel_fn(np.array(q2), np.array(v2), tau).tolist()
    v3 = [v + half * a for v, a in zip(v1, a2, strict=True)]
    q3 = [q + half * v for q, v in zip(q0, v2, strict=True)]
    a3 = accel_fn(np.array(q3), np.array(v3), tau).tolist()
    v4 = [v + h * a for v, a in zip(v1, a3, strict=True)]
    q4 = [q + h * v for q, v in zip(q0, v3, strict=True)]
    a4 = accel_fn(np.array(q4), np.array(v4), tau).tolist()
    q_next = [q + sixth * (k1 + 2.0 * k2 + 2.0 * k3 + k4) for q, k1, k2, k3, k4 in zip(q0, v1, v2, v3, v4, strict=True)]
    v_next = [v + sixth * (k1 + 2.0 * k2 + 2.0 * k3 + k4) for v, k1, k2, k3, k4 in zip(v1, a1, a2, a3, a4, strict=True)]
    return np.array(q_next), np.array(v_next)


def semi_implicit_euler_step(
    accel_fn: AccelFn, q: np.ndarray, v: np.ndarray, tau: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """One semi-implicit Euler step: v⁺ = v + dt a(q, v, τ), q⁺ = q + dt v⁺."""
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    v_next = v + float(dt) * accel_fn(q, v, np.asarray(tau, dtype=float))
    return q + float(dt) * v_next, v_next
