"""Computed-torque PD on the nominal model (zhang2011 eq. 8).

    tau = M0(q) (q̈d − Kv ė − Kp e) + V0(q, q̇) q̇ + G0(q),   e = q − qd

M0, V0 q̇ and G0 come from the nominal Pinocchio model (the URDF on
/robot_description), which reproduces the paper's closed forms.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rehab_contracts.robot_model import RobotModel
from rehab_control.core.laws.base import LawBase, LawInput, gain_vector
from rehab_control.core.laws.gains import PDGains


@dataclass(frozen=True)
class ComputedTorqueSettings(PDGains):
    """Kp and Kv of zhang2011 eq. 8 (16 and 8)."""


class ComputedTorqueLaw(LawBase):
    name = "computed_torque"
    Settings = ComputedTorqueSettings

    def __init__(self, model: RobotModel, settings: ComputedTorqueSettings | None = None) -> None:
        s = settings or ComputedTorqueSettings()
        self.settings = s
        self.model = model
        self.kp = gain_vector(s.kp, model.nq, "kp")
        self.kv = gain_vector(s.kv, model.nq, "kv")

    def compute(self, x: LawInput) -> np.ndarray:
        e = x.q - x.qd
        de = x.v - x.vd
        a = x.ad - self.kv * de - self.kp * e
        return self.model.inverse_dynamics(x.q, x.v, a)   # M0 a + V0 q̇ + G0: one RNEA

    def reset(self) -> None:
        pass
