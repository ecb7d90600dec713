"""A sinusoid on one joint (pehlivan2013: wrist flexion/extension, 0.95 Hz,
0.3 rad amplitude, 9 s), with analytic velocity and acceleration; every
other joint holds its start pose."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rehab_contracts.params import CheckedSettings, setting


@dataclass(frozen=True)
class JointSine(CheckedSettings):
    """q_j(t) = offset + A sin(2π f t) on joint j; the ``sine_*`` fields are the
    interpolator's parameters. ``hold``: the positions the other joints keep
    (the robot's start pose; empty = 0 until it is known)."""

    n_joints: int = 1
    joint: int = setting(0, "sine source: index of the joint that moves", 0, 100, name="sine_joint")
    amplitude_rad: float = setting(0.3, "sine source: amplitude [rad] (pehlivan2013: 0.3)", 0.0, 10.0,
                                   name="sine_amplitude_rad")
    frequency_hz: float = setting(0.95, "sine source: frequency [Hz] (pehlivan2013: 0.95)", 1e-3, 100.0,
                                  name="sine_frequency_hz")
    offset_rad: float = setting(0.0, "sine source: centre [rad]", -10.0, 10.0, name="sine_offset_rad")
    hold: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        super().__post_init__()
        if not 0 <= self.joint < self.n_joints:
            raise ValueError(f"sine joint index {self.joint} outside 0..{self.n_joints - 1}")
        if self.frequency_hz <= 0 or not math.isfinite(self.amplitude_rad):
            raise ValueError("sine needs a positive frequency and a finite amplitude")
        if self.hold and len(self.hold) != self.n_joints:
            raise ValueError(f"sine hold pose has {len(self.hold)} values for {self.n_joints} joints")

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        w = 2.0 * math.pi * self.frequency_hz
        q, qd, qdd = (np.zeros(self.n_joints) for _ in range(3))
        if self.hold:
            q[:] = self.hold
        q[self.joint] = self.offset_rad + self.amplitude_rad * math.sin(w * t)
        qd[self.joint] = self.amplitude_rad * w * math.cos(w * t)
        qdd[self.joint] = -self.amplitude_rad * w * w * math.sin(w * t)
        return q, qd, qdd
