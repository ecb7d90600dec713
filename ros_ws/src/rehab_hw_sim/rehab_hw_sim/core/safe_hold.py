"""The plant's safe-hold law, derived from the robot's own model (no rclpy).

A fixed stiff PD (2000 N m/rad, 100 N m s/rad) holds a 10 kg leg and turns a
light robot into a limit cycle: with an inertia of 0.01 kg m^2 at 1 kHz the
damping alone is kd·dt/m = 10 per period, far past the sampled loop's
stability (2), so the torque jumps between its limits. The hold here is a
critically damped second-order motion per joint i, scaled by the joint's
inertia at the pose where the hold began (the diagonal of the nominal
model's M(q), Pinocchio's CRBA)::

    tau_i = g_i(q) + m_i (w_i^2 (target_i - q_i) - 2 w_i qdot_i)

with the natural frequency w_i the largest that respects all of

* the sampling: w_i·dt <= ``sample_share`` (well inside the discrete loop's
  stability for any inertia), and w_i <= ``OMEGA_MAX_RPS``;
* the joint's effort limit: the hold's peak torque beyond gravity, m_i w_i
  |qdot_i| (see below), fits in effort_i - |g_i(q)| at the joint's speed
  when the hold began (at least ``MIN_SPEED_SHARE`` of its velocity limit,
  so a hold begun at rest still has the headroom to stop a push);
* the configured ceilings ``kp_max`` = m_i w_i^2 and ``kd_max`` = 2 m_i w_i.

The damped stop comes first: the target is the point where that motion
comes to rest without reversing, target_i = q_i + qdot_i / w_i at the hold's
start (the error -qdot/w with velocity qdot makes the critically damped
response x(t) = x0 e^{-w t}: the joint slows monotonically, its deceleration
w |qdot| at most, and stays there), clamped inside the joint's range. A
joint at rest is held where it is.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: the hold's natural frequency times the period, at most (the sampled loop
#: of a critically damped PD is stable up to w·dt ~ 1: a margin of 5)
SAMPLE_SHARE = 0.2
#: the hold's natural frequency at most [rad/s]: about what the old fixed
#: gains gave the zhang2011 hip, so encoder quanta and model error are not
#: amplified into the torque
OMEGA_MAX_RPS = 40.0
#: the gains are sized for at least this share of the velocity limit
MIN_SPEED_SHARE = 0.1
#: the share of a joint's range kept between a hold target and the limit switch
RANGE_MARGIN_SHARE = 0.01


@dataclass(frozen=True)
class HoldGains:
    """Per joint: the inertia the hold was derived for and its natural frequency."""

    inertia: np.ndarray      # m_i [kg m^2 | kg]
    omega: np.ndarray        # w_i [rad/s]

    @property
    def kp(self) -> np.ndarray:
        """Stiffness m_i w_i^2 [N m/rad]."""
        return self.inertia * self.omega ** 2

    @property
    def kd(self) -> np.ndarray:
        """Damping 2 m_i w_i [N m s/rad]."""
        return 2.0 * self.inertia * self.omega


def hold_gains(mass_matrix: np.ndarray, gravity: np.ndarray, effort: np.ndarray, velocity: np.ndarray,
               speed: np.ndarray, period_s: float, kp_max: float, kd_max: float,
               sample_share: float = SAMPLE_SHARE) -> HoldGains:
    """The hold's gains at one pose and `speed` |qdot| (module doc): inertia =
    diag M(q); `velocity` the joints' limits."""
    m = np.maximum(np.diag(np.atleast_2d(mass_matrix)).astype(float), 1e-12)
    headroom = np.maximum(np.asarray(effort, dtype=float) - np.abs(np.asarray(gravity, dtype=float)), 0.0)
    v_ref = np.maximum(np.abs(np.asarray(speed, dtype=float)), MIN_SPEED_SHARE * np.asarray(velocity, dtype=float))
    bounds = np.vstack([
        np.full(m.shape, min(sample_share / period_s, OMEGA_MAX_RPS)),
        headroom / (m * v_ref),
        np.sqrt(kp_max / m),
        kd_max / (2.0 * m),
    ])
    # a joint with no headroom (gravity at or past its effort limit) gets the
    # smallest positive gain: the hold saturates and the layer escalates
    omega = np.maximum(bounds.min(axis=0), 1e-6)
    return HoldGains(m, omega)


def stop_target(q: np.ndarray, v: np.ndarray, gains: HoldGains, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Where the damped stop from (q, v) comes to rest (module doc), inside the range."""
    margin = RANGE_MARGIN_SHARE * (np.asarray(upper) - np.asarray(lower))
    target = np.asarray(q, dtype=float) + np.asarray(v, dtype=float) / gains.omega
    return np.clip(target, np.asarray(lower) + margin, np.asarray(upper) - margin)


def hold_torque(gravity: np.ndarray, gains: HoldGains, target: np.ndarray, q: np.ndarray,
                v: np.ndarray) -> np.ndarray:
    """tau = g(q) + m (w^2 (target - q) - 2 w qdot), before any clipping."""
    w = gains.omega
    return np.asarray(gravity, dtype=float) + gains.inertia * (w * w * (target - q) - 2.0 * w * np.asarray(v))
