"""PD with gravity compensation on the nominal model.

    tau = −Kp e − Kd ė + G0(q),   e = q − qd

(pan2013 eq. 5 without its integral term; the PID of the controllers issue
adds it.)
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rehab_contracts.robot_model import RobotModel
from rehab_control.core.laws.base import LawBase, LawInput, gain_vector
from rehab_control.core.laws.gains import PDGains


@dataclass(frozen=True)
class PDGravitySettings(PDGains):
    """PD with gravity compensation: Kp and Kd (pan2013 eq. 5 without Ki)."""


class PDGravityLaw(LawBase):
    name = "pd_gravity"
    Settings = PDGravitySettings

    def __init__(self, model: RobotModel, settings: PDGravitySettings | None = None) -> None:
        s = settings or PDGravitySettings()
        self.settings = s
        self.model = model
        self.kp = gain_vector(s.kp, model.nq, "kp")
        self.kv = gain_vector(s.kv, model.nq, "kv")

    def compute(self, x: LawInput) -> np.ndarray:
        return -self.kp * (x.q - x.qd) - self.kv * (x.v - x.vd) + self.model.gravity(x.q)

    def reset(self) -> None:
        pass
