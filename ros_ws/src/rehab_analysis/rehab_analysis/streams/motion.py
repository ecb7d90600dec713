"""Range of motion and peak velocity per joint, over every ``/joint_states`` sample."""
from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from numpy.typing import NDArray

from rehab_analysis.streaming import RunningStats

__all__ = ["JointMotion", "MotionStats"]


@dataclass(frozen=True)
class JointMotion:
    """One joint's range of motion [rad] and peak |q̇| [rad/s]; None without samples."""

    rom_min_rad: float | None
    rom_max_rad: float | None
    rom_rad: float | None
    velocity_peak_rad_s: float | None

    def to_dict(self) -> dict[str, float | None]:
        return asdict(self)


class MotionStats:
    """Position and velocity statistics per joint."""

    def __init__(self, joints: int) -> None:
        self.q = [RunningStats() for _ in range(joints)]
        self.qdot = [RunningStats() for _ in range(joints)]

    def add(self, q: NDArray[Any], qdot: NDArray[Any]) -> None:
        """States (n, J): position [rad], velocity [rad/s]."""
        for j, (sq, sv) in enumerate(zip(self.q, self.qdot, strict=True)):
            sq.add(q[:, j])
            sv.add(qdot[:, j])

    def result(self) -> list[JointMotion]:
        out = []
        for sq, sv in zip(self.q, self.qdot, strict=True):
            have = sq.n > 0
            out.append(JointMotion(sq.min if have else None, sq.max if have else None,
                                   (sq.max - sq.min) if have else None, sv.peak))
        return out
