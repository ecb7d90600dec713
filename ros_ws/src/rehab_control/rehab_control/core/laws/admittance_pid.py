"""Position-based impedance (admittance) feeding the PID (pan2013 eqs. 4-5).

The measured interaction shapes the reference: per joint

    Md Δq̈ + Dd Δq̇ + Kd Δq = τ_ext,      q_r = qd + Δq               (4)

with τ_ext = Jᵀ F the force the limb applies on the sensor mapped to the
joints, and the PID with gravity compensation tracks q_r (eq. 5). Sign
convention: a push of the limb on the sensor in a direction makes the
reference — and so the robot — yield in that direction (tested). Δq is
integrated with semi-implicit Euler at the control period. pan2013 does not
give Md, Dd, Kd: they are parameters (choose them on a calibration case).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rehab_contracts.robot_model import RobotModel
from rehab_control.core.laws.base import LawBase, LawInput, gain_vector
from rehab_control.core.laws.gains import ImpedanceGains, PIDGains
from rehab_control.core.laws.pid_gravity import PIDGravityLaw


@dataclass(frozen=True)
class AdmittancePIDSettings(PIDGains, ImpedanceGains):
    """The PID of pan2013 eq. 5 and the admittance Md, Dd, Kd of eq. 4 (not given by the paper)."""


class AdmittancePIDLaw(LawBase):
    name = "admittance_pid"
    Settings = AdmittancePIDSettings

    uses_force = True  # the controller waits for the wrench of every step

    def __init__(self, model: RobotModel, settings: AdmittancePIDSettings | None = None) -> None:
        s = settings or AdmittancePIDSettings()
        self.settings = s
        self.model = model
        n = model.nq
        self.pid = PIDGravityLaw(model, s)
        self.md = gain_vector(s.impedance_mass, n, "impedance_mass")
        if np.any(self.md <= 0):
            raise ValueError("impedance_mass must be positive")
        self.dd = gain_vector(s.impedance_damping, n, "impedance_damping")
        self.stiffness = gain_vector(s.impedance_stiffness, n, "impedance_stiffness")
        self._dq = [0.0] * n
        self._dv = [0.0] * n

    @property
    def dq(self) -> np.ndarray:
        """Δq of eq. 4 per joint [rad] (a copy)."""
        return np.array(self._dq)

    @property
    def dv(self) -> np.ndarray:
        """Δq̇ of eq. 4 per joint [rad/s] (a copy)."""
        return np.array(self._dv)

    def compute(self, x: LawInput) -> np.ndarray:
        q, qd, v, vd = [np.asarray(a, dtype=float).tolist() for a in (x.q, x.qd, x.v, x.vd)]
        n = len(q)
        tau_ext = [0.0] * n if x.tau_ext is None else np.asarray(x.tau_ext, dtype=float).tolist()
        md, dd, ks, dq, dv, dt = self.md.tolist(), self.dd.tolist(), self.stiffness.tolist(), self._dq, self._dv, x.dt
        for i in range(n):   # eq. 4 per joint, semi-implicit Euler
            acc = (tau_ext[i] - dd[i] * dv[i] - ks[i] * dq[i]) / md[i]
            dv[i] = dv[i] + acc * dt
            dq[i] = dq[i] + dv[i] * dt
        # the PID of eq. 5 tracks the shaped reference q_r = qd + Δq
        return np.array(self.pid.torque(x.q, q, v, [qd[i] + dq[i] for i in range(n)],
                                        [vd[i] + dv[i] for i in range(n)], dt))

    def reset(self) -> None:
        self.pid.reset()
        n = len(self._dq)
        self._dq = [0.0] * n
        self._dv = [0.0] * n
