"""Plain PD, no model terms: tau = −Kp e − Kd ė.

pehlivan2013 compares its adaptive controller with this PD "using the same
feedback gains": from F = −K_D r = −K_D ė − K_D Λ e, Kp = K_D Λ and Kd = K_D.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rehab_contracts.robot_model import RobotModel
from rehab_control.core.laws.base import LawBase, LawInput, gain_vector
from rehab_control.core.laws.gains import PDGains


@dataclass(frozen=True)
class PDSettings(PDGains):
    """Plain PD: Kp and Kd (pehlivan2013's comparison: Kp = K_D Λ, Kd = K_D)."""


class PDLaw(LawBase):
    name = "pd"
    Settings = PDSettings

    def __init__(self, model: RobotModel, settings: PDSettings | None = None) -> None:
        s = settings or PDSettings()
        self.settings = s
        self.kp = gain_vector(s.kp, model.nq, "kp")
        self.kv = gain_vector(s.kv, model.nq, "kv")

    def compute(self, x: LawInput) -> np.ndarray:
        return -self.kp * (x.q - x.qd) - self.kv * (x.v - x.vd)

    def reset(self) -> None:
        pass
