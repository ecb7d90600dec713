"""The therapist's hand in robototherapy teaching (akdogan2011 section 5.6:
"the PT ... assists the patient manually to perform the required motion with
the RM"): a PD pull on the limb toward the motion the therapist intends
(an LSPB through the taught ROM, repeated), saturated at what a hand pushes.
The hand acts on the limb, so the force sensors measure it.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rehab_contracts.robot_model import RobotModel
from rehab_hw_sim.core.limb_motion import THERAPIST_HAND, MotionConfig


def therapist_config(d: dict) -> MotionConfig:
    """The therapist's hand from scenario data (a YAML mapping) over its defaults."""
    return MotionConfig.from_dict(d, "therapist", THERAPIST_HAND)


@dataclass
class TherapistHand:
    """The hand's pull on the limb toward the intended motion, start -> far end -> start repeated."""

    model: RobotModel
    config: MotionConfig = field(default_factory=lambda: MotionConfig(**THERAPIST_HAND))

    def __post_init__(self) -> None:
        c = self.config
        c.validate("therapist")
        if c.joint not in self.model.joint_names:
            raise ValueError(f"therapist joint {c.joint!r} is not one of {self.model.joint_names}")
        self.j = self.model.joint_names.index(c.joint)
        self.path = c.path(c.there_and_back())

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        c = self.config
        qi, vi, _ = self.path.sample(t)
        tau = np.zeros(self.model.nq)
        tau[self.j] = float(np.clip(c.kp_nm_rad * (qi - q[self.j]) + c.kd_nm_s_rad * (vi - v[self.j]),
                                    -c.max_torque_nm, c.max_torque_nm))
        return tau
