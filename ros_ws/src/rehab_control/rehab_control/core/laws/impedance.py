"""Impedance control, Hogan's law in the joint-space form given by Yoshikawa
(akdogan2011's section 4 is missing from the text; docs/papers.md):

    τ = M [Md⁻¹ (Dd (q̇d − q̇) + Kd (qd − q) − τ_F) + q̈d] + h_N + τ_F

with h_N the Coriolis/centrifugal and gravity terms of the nominal model and
τ_F = Jᵀ F_robot the torque of the force the robot applies to the limb. Our
wrench convention is the force the limb applies on the sensor, so
F_robot = −F and τ_F = −τ_ext: a push makes the robot yield in the push's
direction (tested). The impedance is per joint (the task is the joint
space; the sensor force reaches it through the sensor frame's Jacobian).
Units are SI: akdogan2011's Kd in N/° and Dd in N s/° at the sensor radius r
convert as Kd_SI = Kd · r² · 180/π [N m/rad] (done at the HMI boundary).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rehab_contracts.robot_model import RobotModel
from rehab_control.core.laws.base import LawBase, LawInput, gain_vector
from rehab_control.core.laws.gains import ImpedanceGains


@dataclass(frozen=True)
class ImpedanceSettings(ImpedanceGains):
    """Md, Dd, Kd of Hogan's law (akdogan2011 gives them per exercise; the HMI sets them)."""


class ImpedanceLaw(LawBase):
    name = "impedance"
    Settings = ImpedanceSettings

    uses_force = True  # the controller waits for the wrench of every step

    def __init__(self, model: RobotModel, settings: ImpedanceSettings | None = None) -> None:
        s = settings or ImpedanceSettings()
        self.settings = s
        self.model = model
        n = model.nq
        self.md = gain_vector(s.impedance_mass, n, "impedance_mass")
        if np.any(self.md <= 0):
            raise ValueError("impedance_mass must be positive")
        self.dd = gain_vector(s.impedance_damping, n, "impedance_damping")
        self.stiffness = gain_vector(s.impedance_stiffness, n, "impedance_stiffness")

    def compute(self, x: LawInput) -> np.ndarray:
        tau_f = -(np.zeros_like(x.q) if x.tau_ext is None else x.tau_ext)
        a = (self.dd * (x.vd - x.v) + self.stiffness * (x.qd - x.q) - tau_f) / self.md + x.ad
        return self.model.mass_matrix(x.q) @ a + self.model.nonlinear_effects(x.q, x.v) + tau_f

    def reset(self) -> None:
        pass
