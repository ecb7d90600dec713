"""PD with gravity compensation on the nominal model.

    tau = −Kp e − Kd ė + G0(q),   e = q − qd

(pan2013 eq. 5 without its integral term; the PID of the controllers issue
adds it.)
"""
from __future__ import annotations

import numpy as np

from rehab_contracts.robot_model import RobotModel
from rehab_control.core.laws.base import LawBase, LawInput, gain_vector


class PDGravityLaw(LawBase):
    name = "pd_gravity"

    def __init__(self, model: RobotModel, kp, kv) -> None:  # defaults: laws/parameters.py, once
        self.model = model
        self.kp = gain_vector(kp, model.nq, "kp")
        self.kv = gain_vector(kv, model.nq, "kv")

    @classmethod
    def from_params(cls, model: RobotModel, p) -> "PDGravityLaw":
        return cls(model, p["kp"], p["kv"])

    def compute(self, x: LawInput) -> np.ndarray:
        return -self.kp * (x.q - x.qd) - self.kv * (x.v - x.vd) + self.model.gravity(x.q)

    def reset(self) -> None:
        pass
