"""The motion a person means the patient's limb to make, and the servo that
pulls the limb toward it: one shape for the simulated patient
(:mod:`patient_motion`, whose muscles drive their own limb) and the
therapist's hand (:mod:`therapist`, akdogan2011 section 5.6).

The intent is an LSPB (rehab_contracts.motion_profile) of one joint through
the ROM at a speed, with dwells and repetitions, from ``start_s``; the servo a
PD on it, saturated at ``max_torque_nm``. The defaults are a patient's
muscles; the therapist's hand has its own (:data:`THERAPIST_HAND`). The
numbers are not the paper's (it gives none): ours, each a field.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import ClassVar

from rehab_contracts.motion_profile import Path

DEG = math.pi / 180.0


@dataclass
class MotionConfig:
    joint: str = "knee_flexion"
    rom_deg: tuple[float, float] = (20.0, 80.0)
    speed_deg_s: float = 20.0
    accel_deg_s2: float = 300.0
    repetitions: int = 1
    dwell_s: float = 0.3
    start_s: float = 0.5
    kp_nm_rad: float = 600.0
    kd_nm_s_rad: float = 30.0
    max_torque_nm: float = 150.0

    who: ClassVar[str] = "motion"      # who moves this way, in messages

    @classmethod
    def from_dict(cls, d: dict, who: str | None = None, defaults: dict | None = None) -> "MotionConfig":
        """From scenario data (a YAML mapping), over `defaults`; unknown fields are refused."""
        who = who or cls.who
        names = {f.name for f in fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise ValueError(f"unknown {who} field(s) {sorted(unknown)}; fields: {sorted(names)}")
        cfg = cls(**{**(defaults or {}), **{k: (tuple(v) if k == "rom_deg" else v) for k, v in d.items()}})
        cfg.validate(who)
        return cfg

    def validate(self, who: str | None = None) -> None:
        who = who or self.who
        if len(self.rom_deg) != 2 or self.rom_deg[0] == self.rom_deg[1]:
            raise ValueError(f"{who} rom_deg needs two different angles, got {self.rom_deg}")
        for k in ("speed_deg_s", "accel_deg_s2", "max_torque_nm"):
            if not getattr(self, k) > 0:
                raise ValueError(f"{who} {k} must be positive")
        if self.repetitions < 1:
            raise ValueError(f"{who} repetitions must be >= 1")

    @property
    def rom_rad(self) -> tuple[float, float]:
        a, b = self.rom_deg
        return a * DEG, b * DEG

    def path(self, points: list[float]) -> Path:
        """The intended motion through `points` [rad] at this speed, acceleration and dwell, from start_s."""
        return Path(points, self.speed_deg_s * DEG, self.accel_deg_s2 * DEG, self.dwell_s, t0=self.start_s)

    def there_and_back(self) -> list[float]:
        """Start -> far end -> start, ``repetitions`` times [rad]."""
        a, b = self.rom_rad
        return [a] + [b, a] * self.repetitions


# The therapist's hand (akdogan2011 section 5.6: "the PT ... assists the patient manually"): ours
THERAPIST_HAND = {"rom_deg": (20.0, 70.0), "accel_deg_s2": 200.0, "repetitions": 2, "kp_nm_rad": 400.0,
                  "kd_nm_s_rad": 20.0, "max_torque_nm": 80.0}
