"""Joint (SI) ↔ drive units of one CiA 402 axis.

The drive counts its motor encoder in increments (0x6064), its velocity in
increments per second or motor rpm (0x606C), and its torque in per mille
of the motor's rated torque (0x6071, 0x6072, 0x6077; the rated torque is
0x6076 in mN m). Between the motor and the joint sit a gear of ratio
``gear_ratio`` (motor turns per output turn) and, for a prismatic joint, a
screw of ``lead_m`` metres per output turn. ``direction`` (±1) and
``offset_counts`` (the increment count at joint zero) place the joint's zero
and positive sense:

    counts = offset_counts + direction · q · r · cpr / (2π)
    τ_joint = direction · r · T_motor        (power balance, lossless gear)

with r the motor angle per joint unit [rad/rad or rad/m]: ``gear_ratio`` for
a revolute joint, 2π·gear_ratio/lead_m for a prismatic one.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

INT16_MAX = 32767
UINT16_MAX = 65535
INT32_MIN, INT32_MAX = -(2**31), 2**31 - 1
VELOCITY_UNITS = ("increments_per_s", "motor_rpm")


@dataclass(frozen=True)
class AxisScaling:
    """One joint's conversion; every field from the drive's YAML entry."""

    encoder_counts_per_rev: int           # motor encoder increments per motor turn
    gear_ratio: float = 1.0               # motor turns per output turn
    rated_torque_nm: float = 1.0          # motor rated torque (0x6076 / 1000) [N m]
    direction: int = 1                    # +1 or -1
    offset_counts: int = 0                # increments at joint zero
    prismatic: bool = False
    lead_m: float = 0.0                   # prismatic: metres per output turn
    velocity_unit: str = "increments_per_s"

    def __post_init__(self) -> None:
        if self.encoder_counts_per_rev <= 0:
            raise ValueError(f"encoder_counts_per_rev must be > 0, got {self.encoder_counts_per_rev}")
        if not (math.isfinite(self.gear_ratio) and self.gear_ratio > 0):
            raise ValueError(f"gear_ratio must be > 0, got {self.gear_ratio}")
        if not (math.isfinite(self.rated_torque_nm) and self.rated_torque_nm > 0):
            raise ValueError(f"rated torque must be > 0, got {self.rated_torque_nm} N m")
        if self.direction not in (1, -1):
            raise ValueError(f"direction must be 1 or -1, got {self.direction}")
        if self.prismatic and not (math.isfinite(self.lead_m) and self.lead_m > 0):
            raise ValueError(f"a prismatic joint needs lead_m > 0 (metres per output turn), got {self.lead_m}")
        if self.velocity_unit not in VELOCITY_UNITS:
            raise ValueError(f"velocity_unit must be one of {VELOCITY_UNITS}, got {self.velocity_unit!r}")

    @property
    def motor_rad_per_unit(self) -> float:
        """r: motor angle [rad] per joint rad (revolute) or per joint metre (prismatic)."""
        return 2 * math.pi * self.gear_ratio / self.lead_m if self.prismatic else self.gear_ratio

    @property
    def counts_per_unit(self) -> float:
        """Increments per joint rad (or metre)."""
        return self.motor_rad_per_unit * self.encoder_counts_per_rev / (2 * math.pi)

    @property
    def resolution(self) -> float:
        """One increment in joint units [rad | m]."""
        return 1.0 / self.counts_per_unit

    @property
    def effort_per_mille(self) -> float:
        """Joint torque [N m] (or force [N]) of one per mille of rated torque."""
        return self.rated_torque_nm * self.motor_rad_per_unit / 1000.0

    # ------------------------------------------------------------ drive -> joint
    def position(self, counts: int) -> float:
        return self.direction * (counts - self.offset_counts) / self.counts_per_unit

    def velocity(self, value: int) -> float:
        if self.velocity_unit == "motor_rpm":
            return self.direction * value * 2 * math.pi / 60.0 / self.motor_rad_per_unit
        return self.direction * value / self.counts_per_unit

    def effort(self, per_mille: int) -> float:
        return self.direction * per_mille * self.effort_per_mille

    # ------------------------------------------------------------ joint -> drive
    def counts(self, q: float) -> int:
        return _clip(self.offset_counts + round(self.direction * q * self.counts_per_unit), INT32_MIN, INT32_MAX)

    def velocity_value(self, v: float) -> int:
        if self.velocity_unit == "motor_rpm":
            raw = self.direction * v * self.motor_rad_per_unit * 60.0 / (2 * math.pi)
        else:
            raw = self.direction * v * self.counts_per_unit
        return _clip(round(raw), INT32_MIN, INT32_MAX)

    def torque_per_mille(self, effort: float, limit_per_mille: int = INT16_MAX) -> int:
        """The target torque 0x6071 for a joint effort, clipped to ±limit (a
        non-finite effort gives 0: the caller has already refused it)."""
        if not math.isfinite(effort):
            return 0
        lim = min(int(limit_per_mille), INT16_MAX)
        return _clip(round(self.direction * effort / self.effort_per_mille), -lim, lim)

    def limit_per_mille(self, effort_limit: float) -> int:
        """Max torque 0x6072 [per mille] for a joint effort limit (rounded down,
        so the drive never allows more than the limit)."""
        if not (math.isfinite(effort_limit) and effort_limit > 0):
            raise ValueError(f"torque limit must be > 0, got {effort_limit}")
        return _clip(math.floor(effort_limit / self.effort_per_mille + 1e-9), 1, min(UINT16_MAX, INT16_MAX))


def _clip(value: int, lo: int, hi: int) -> int:
    return lo if value < lo else hi if value > hi else int(value)
