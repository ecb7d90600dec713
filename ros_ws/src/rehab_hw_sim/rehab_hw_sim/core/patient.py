"""Patient models: the joint torques the patient's own muscles add.

zhang2011 (docs/papers.md): the patient supplies 20 % of the total joint torque;
here that is modelled as ``share`` × the inverse-dynamics torque of the
reference on the nominal model. Later components (tremor, twitch, spasm,
passive stiffness, resisting) will be further :class:`PatientTorqueModel`
subclasses, summed by the plant; they are not built yet.
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np

from rehab_contracts.robot_model import RobotModel


class PatientTorqueModel(ABC):
    """Interface of a patient torque component (joint space, N m)."""

    @abstractmethod
    def torque(self, qd: np.ndarray, qd_dot: np.ndarray, qd_ddot: np.ndarray) -> np.ndarray:
        """Joint torque (nq,) the patient applies, given the reference (qd, q̇d, q̈d)."""


class VoluntaryTorqueModel(PatientTorqueModel):
    """Voluntary effort τ_h = share × ID_nominal(qd, q̇d, q̈d) (zhang2011: share 0.2).

    Raises:
        ValueError: if share is not a finite number in [0, 1].
    """

    def __init__(self, model: RobotModel, share: float = 0.2) -> None:
        share = float(share)
        if not math.isfinite(share) or not 0.0 <= share <= 1.0:
            raise ValueError(f"share must be in [0, 1], got {share}")
        self.model = model
        self.share = share

    def torque(self, qd: np.ndarray, qd_dot: np.ndarray, qd_ddot: np.ndarray) -> np.ndarray:
        """share × (M0(qd) q̈d + V0(qd, q̇d) q̇d + G0(qd))."""
        return self.share * self.model.inverse_dynamics(qd, qd_dot, qd_ddot)
