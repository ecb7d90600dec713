"""The therapist's hand in robototherapy teaching (akdogan2011 section 5.6:
"the PT ... assists the patient manually to perform the required motion with
the RM"): a PD pull on the limb toward the motion the therapist intends
(an LSPB through the taught ROM, repeated), saturated at what a hand pushes.
The hand acts on the limb, so the force sensors measure it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from rehab_contracts.motion_profile import Path
from rehab_contracts.robot_model import RobotModel

DEG = math.pi / 180.0


@dataclass
class TherapistConfig:
    joint: str = "knee_flexion"
    rom_deg: tuple[float, float] = (20.0, 70.0)
    speed_deg_s: float = 20.0
    accel_deg_s2: float = 200.0
    repetitions: int = 2
    dwell_s: float = 0.3
    start_s: float = 0.5
    kp_nm_rad: float = 400.0
    kd_nm_s_rad: float = 20.0
    max_torque_nm: float = 80.0

    @classmethod
    def from_dict(cls, d: dict) -> "TherapistConfig":
        names = {f.name for f in fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise ValueError(f"unknown therapist field(s) {sorted(unknown)}; fields: {sorted(names)}")
        cfg = cls(**{k: (tuple(v) if k == "rom_deg" else v) for k, v in d.items()})
        if cfg.speed_deg_s <= 0 or cfg.accel_deg_s2 <= 0 or cfg.repetitions < 1:
            raise ValueError("therapist speed, acceleration and repetitions must be positive")
        return cfg


@dataclass
class TherapistHand:
    model: RobotModel
    config: TherapistConfig = field(default_factory=TherapistConfig)

    def __post_init__(self) -> None:
        c = self.config
        if c.joint not in self.model.joint_names:
            raise ValueError(f"therapist joint {c.joint!r} is not one of {self.model.joint_names}")
        self.j = self.model.joint_names.index(c.joint)
        a, b = (x * DEG for x in c.rom_deg)
        self.path = Path([a] + [b, a] * c.repetitions, c.speed_deg_s * DEG, c.accel_deg_s2 * DEG, c.dwell_s,
                         t0=c.start_s)

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        c = self.config
        qi, vi, _ = self.path.sample(t)
        tau = np.zeros(self.model.nq)
        tau[self.j] = float(np.clip(c.kp_nm_rad * (qi - q[self.j]) + c.kd_nm_s_rad * (vi - v[self.j]),
                                    -c.max_torque_nm, c.max_torque_nm))
        return tau
