"""Fixed-step integrators for the plant state (q, v) under a held torque.

The controller's command is applied with a zero-order hold: τ is constant over
the whole period dt, as a digital controller's DAC holds it. Both steppers take
``accel_fn(q, v, tau) -> q̈`` (e.g. :meth:`RealPlant.acceleration`) and assume a
Euclidean configuration (revolute/prismatic joints, q̇ = v).

Choice: classical RK4 is the default. Its local error is O(dt^5) (global
O(dt^4)), at 4 dynamics evaluations per step; at 1 kHz that is 4 ABA-sized
calls per 1 ms step, affordable in Python and accurate enough that the
integration error is far below the tracking errors of docs/papers.md (|e| < 5 mrad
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
    """One classical RK4 step of q̇ = v, v̇ = accel_fn(q, v, τ), τ held over dt
    (``accel_fn`` gets and returns arrays; the step is :func:`rk4_step_floats`)."""
    tau = np.asarray(tau, dtype=float)

    def accel(qs: list[float], vs: list[float]) -> list[float]:
        return np.asarray(accel_fn(np.array(qs), np.array(vs), tau), dtype=float).tolist()

    q_next, v_next = rk4_step_floats(accel, np.asarray(q, dtype=float).tolist(), np.asarray(v, dtype=float).tolist(), dt)
    return np.array(q_next), np.array(v_next)


def rk4_step_floats(
    accel: Callable[[list[float], list[float]], list[float]], q: list[float], v: list[float], dt: float
) -> tuple[list[float], list[float]]:
    """The RK4 step on lists of floats, ``accel(q, v) -> q̈`` (τ held by the caller).

    The stage arithmetic runs joint by joint in Python floats (for the few
    joints of these robots a numpy operation costs ten times the arithmetic);
    each operation is the one the array form q + (h/2) k1q, ... would do, in
    the same order, so the result is the same to the last bit.
    """
    h = float(dt)
    half, sixth = 0.5 * h, h / 6.0
    # k_iq = v_i (q̇ = v), k_iv = a_i = accel at stage i
    v1 = v
    a1 = accel(q, v1)
    q2, v2 = _stage(q, v1, half, v1, a1)
    a2 = accel(q2, v2)
    q3, v3 = _stage(q, v1, half, v2, a2)
    a3 = accel(q3, v3)
    q4, v4 = _stage(q, v1, h, v3, a3)
    a4 = accel(q4, v4)
    q_next, v_next = [], []
    for j in range(len(q)):
        q_next.append(q[j] + sixth * (v1[j] + 2.0 * v2[j] + 2.0 * v3[j] + v4[j]))
        v_next.append(v1[j] + sixth * (a1[j] + 2.0 * a2[j] + 2.0 * a3[j] + a4[j]))
    return q_next, v_next


def _stage(q: list[float], v: list[float], c: float, kq: list[float], kv: list[float]) -> tuple[
        list[float], list[float]]:
    """The state of an RK4 stage: (q + c k_q, v + c k_v), joint by joint."""
    qs, vs = [], []
    for j in range(len(q)):
        qs.append(q[j] + c * kq[j])
        vs.append(v[j] + c * kv[j])
    return qs, vs


def semi_implicit_euler_step(
    accel_fn: AccelFn, q: np.ndarray, v: np.ndarray, tau: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """One semi-implicit Euler step: v⁺ = v + dt a(q, v, τ), q⁺ = q + dt v⁺."""
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    v_next = v + float(dt) * accel_fn(q, v, np.asarray(tau, dtype=float))
    return q + float(dt) * v_next, v_next
