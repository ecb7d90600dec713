"""PID with gravity compensation on the nominal model (pan2013 eq. 5).

    tau = −Kp e − Ki ∫e dt − Kd ė + G0(q),   e = q − qd

pan2013 gives Kp = 300, Ki = 0.5, Kd = 1.5 (printed with garbled subscripts).
Anti-windup: the integral is clamped to ±integral_limit [rad s], and it does
not integrate while the output is saturated at the model's effort limits in
the direction that would saturate it further (conditional integration).
The per-step arithmetic is joint by joint in plain floats (for a few joints
numpy's per-call cost is the cost).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rehab_contracts.robot_model import RobotModel
from rehab_control.core.laws.base import LawBase, LawInput, gain_vector
from rehab_control.core.laws.gains import PIDGains


@dataclass(frozen=True)
class PIDGravitySettings(PIDGains):
    """Kp, Ki, Kd of pan2013 eq. 5 and the anti-windup bound."""


class PIDGravityLaw(LawBase):
    name = "pid_gravity"
    Settings = PIDGravitySettings

    def __init__(self, model: RobotModel, settings: PIDGains | None = None) -> None:
        s = settings or PIDGravitySettings()
        self.settings = s
        self.model = model
        n = model.nq
        self.kp = gain_vector(s.kp, n, "kp")
        self.ki = gain_vector(s.ki, n, "ki")
        self.kv = gain_vector(s.kv, n, "kv")
        self.integral_limit = gain_vector(s.integral_limit, n, "integral_limit")
        self._integral = [0.0] * n

    @property
    def integral(self) -> np.ndarray:
        """∫e dt per joint [rad s] (a copy)."""
        return np.array(self._integral)

    @integral.setter
    def integral(self, value: np.ndarray) -> None:
        self._integral = np.asarray(value, dtype=float).reshape(self.kp.size).tolist()

    def compute(self, x: LawInput) -> np.ndarray:
        q, qd, v, vd = [np.asarray(a, dtype=float).tolist() for a in (x.q, x.qd, x.v, x.vd)]
        return np.array(self.torque(x.q, q, v, qd, vd, x.dt))

    def torque(self, q_array: np.ndarray, q: list[float], v: list[float], qd: list[float], vd: list[float],
               dt: float) -> list[float]:
        """Eq. 5 per joint on floats (``q_array``: q for the gravity term G0(q))."""
        g = self.model.gravity(q_array).tolist()
        kp, ki, kv = self.kp.tolist(), self.ki.tolist(), self.kv.tolist()
        bound, limit, integral = self.integral_limit.tolist(), self.model.effort_limit.tolist(), self._integral
        tau = []
        for i in range(len(q)):
            e = q[i] - qd[i]
            pd = -kp[i] * e - kv[i] * (v[i] - vd[i]) + g[i]
            trial = integral[i] + e * dt
            trial = -bound[i] if trial < -bound[i] else bound[i] if trial > bound[i] else trial   # clamp ±limit
            out = pd - ki[i] * trial
            # Integrate only where the output is not pushed further into saturation.
            if not (abs(out) > limit[i] and _sign(out) == _sign(-ki[i] * trial)):
                integral[i] = trial
            tau.append(pd - ki[i] * integral[i])
        return tau

    def reset(self) -> None:
        self._integral = [0.0] * self.kp.size


def _sign(x: float) -> int:
    """np.sign of a number that is not NaN."""
    return (x > 0.0) - (x < 0.0)
