"""PID with gravity compensation on the nominal model (pan2013 eq. 5).

    tau = −Kp e − Ki ∫e dt − Kd ė + G0(q),   e = q − qd

pan2013 gives Kp = 300, Ki = 0.5, Kd = 1.5 (printed with garbled subscripts).
Anti-windup: the integral is clamped to ±integral_limit [rad s], and it does
not integrate while the output is saturated at the model's effort limits in
the direction that would saturate it further (conditional integration).
"""
from __future__ import annotations

import numpy as np

from rehab_contracts.robot_model import RobotModel
from rehab_control.core.laws.base import LawInput, gain_vector


class PIDGravityLaw:
    name = "pid_gravity"

    def __init__(self, model: RobotModel, kp=300.0, ki=0.5, kv=1.5, integral_limit=1.0) -> None:
        self.model = model
        n = model.nq
        self.kp = gain_vector(kp, n, "kp")
        self.ki = gain_vector(ki, n, "ki")
        self.kv = gain_vector(kv, n, "kv")
        self.integral_limit = gain_vector(integral_limit, n, "integral_limit")
        self.integral = np.zeros(n)

    @classmethod
    def from_params(cls, model: RobotModel, p) -> "PIDGravityLaw":
        return cls(model, p["kp"], p["ki"], p["kv"], p["integral_limit"])

    def compute(self, x: LawInput) -> np.ndarray:
        e = x.q - x.qd
        pd = -self.kp * e - self.kv * (x.v - x.vd) + self.model.gravity(x.q)
        # clamp to ±integral_limit (np.clip as minimum(maximum()), without its per-call overhead)
        trial = np.minimum(np.maximum(self.integral + e * x.dt, -self.integral_limit), self.integral_limit)
        tau = pd - self.ki * trial
        limit = self.model.effort_limit
        saturated = np.abs(tau) > limit
        if saturated.any():
            # Integrate only where the output is not pushed further into saturation.
            winding = saturated & (np.sign(tau) == np.sign(-self.ki * trial))
            self.integral = np.where(winding, self.integral, trial)
        else:
            self.integral = trial
        return pd - self.ki * self.integral

    def reset(self) -> None:
        self.integral[:] = 0.0
