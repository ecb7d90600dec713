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
    """One classical RK4 step of q̇ = v, v̇ = accel_fn(q, v, τ), τ held over dt."""
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    tau = np.asarray(tau, dtype=float)
    h = float(dt)
    k1q, k1v = v, accel_fn(q, v, tau)
    v2 = v + 0.5 * h * k1v
    k2q, k2v = v2, accel_fn(q + 0.5 * h * k1q, v2, tau)
    v3 = v + 0.5 * h * k2v
    k3q, k3v = v3, accel_fn(q + 0.5 * h * k2q, v3, tau)
    v4 = v + h * k3v
    k4q, k4v = v4, accel_fn(q + h * k3q, v4, tau)
    q_next = q + (h / 6.0) * (k1q + 2.0 * k2q + 2.0 * k3q + k4q)
    v_next = v + (h / 6.0) * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
    return q_next, v_next


def semi_implicit_euler_step(
    accel_fn: AccelFn, q: np.ndarray, v: np.ndarray, tau: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """One semi-implicit Euler step: v⁺ = v + dt a(q, v, τ), q⁺ = q + dt v⁺."""
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    v_next = v + float(dt) * accel_fn(q, v, np.asarray(tau, dtype=float))
    return q + float(dt) * v_next, v_next
