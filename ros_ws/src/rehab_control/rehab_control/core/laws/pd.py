"""Plain PD, no model terms: tau = −Kp e − Kd ė.

pehlivan2013 compares its adaptive controller with this PD "using the same
feedback gains": from F = −K_D r = −K_D ė − K_D Λ e, Kp = K_D Λ and Kd = K_D.
"""
from __future__ import annotations

import numpy as np

from rehab_contracts.robot_model import RobotModel
from rehab_control.core.laws.base import LawBase, LawInput, gain_vector


class PDLaw(LawBase):
    name = "pd"

    def __init__(self, model: RobotModel, kp, kv) -> None:  # defaults: laws/parameters.py, once
        self.kp = gain_vector(kp, model.nq, "kp")
        self.kv = gain_vector(kv, model.nq, "kv")

    @classmethod
    def from_params(cls, model: RobotModel, p) -> "PDLaw":
        return cls(model, p["kp"], p["kv"])

    def compute(self, x: LawInput) -> np.ndarray:
        return -self.kp * (x.q - x.qd) - self.kv * (x.v - x.vd)

    def reset(self) -> None:
        pass
