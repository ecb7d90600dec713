"""A sinusoid on one joint (pehlivan2013: wrist flexion/extension, 0.95 Hz,
0.3 rad amplitude, 9 s), with analytic velocity and acceleration."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass
class JointSine:
    n_joints: int = 1
    joint: int = 0
    amplitude_rad: float = 0.3
    frequency_hz: float = 0.95
    offset_rad: float = 0.0

    def __post_init__(self) -> None:
        if not 0 <= self.joint < self.n_joints:
            raise ValueError(f"sine joint index {self.joint} outside 0..{self.n_joints - 1}")
        if self.frequency_hz <= 0 or not math.isfinite(self.amplitude_rad):
            raise ValueError("sine needs a positive frequency and a finite amplitude")

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        w = 2.0 * math.pi * self.frequency_hz
        q, qd, qdd = (np.zeros(self.n_joints) for _ in range(3))
        q[:] = 0.0
        q[self.joint] = self.offset_rad + self.amplitude_rad * math.sin(w * t)
        qd[self.joint] = self.amplitude_rad * w * math.cos(w * t)
        qdd[self.joint] = -self.amplitude_rad * w * w * math.sin(w * t)
        return q, qd, qdd
