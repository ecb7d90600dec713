"""Interaction forces at the force/torque sensors: one accumulator per WrenchStamped topic."""
from __future__ import annotations

from typing import Any, TypedDict

import numpy as np
from numpy.typing import NDArray

from rehab_analysis.streaming import RunningStats

__all__ = ["WrenchResult", "WrenchStats"]


class WrenchResult(TypedDict):
    """|F| [N] and |M| [N m] figures of one sensor; None without samples (a JSON object as it is)."""

    samples: int
    force_peak_n: float | None
    force_mean_n: float | None
    force_rms_n: float | None
    #: peak |F_x|, |F_y|, |F_z|
    force_axis_peak_n: list[float | None]
    torque_peak_nm: float | None
    torque_mean_nm: float | None



class WrenchStats:
    """Force and torque magnitudes of one WrenchStamped topic."""

    def __init__(self) -> None:
        self.force = RunningStats()
        self.torque = RunningStats()
        self.axes = [RunningStats() for _ in range(3)]

    def add(self, force: NDArray[Any], torque: NDArray[Any]) -> NDArray[np.float64]:
        """Force [N] and torque [N m] at the sensor, (n, 3) each; returns |F| per row."""
        fm = np.asarray(np.linalg.norm(force, axis=1), dtype=np.float64)
        self.force.add(fm)
        self.torque.add(np.linalg.norm(torque, axis=1))
        for k in range(3):
            self.axes[k].add(force[:, k])
        return fm

    def result(self) -> WrenchResult:
        f, m = self.force, self.torque
        return {"samples": f.n, "force_peak_n": f.peak, "force_mean_n": f.mean, "force_rms_n": f.rms,
                "force_axis_peak_n": [a.peak for a in self.axes], "torque_peak_nm": m.peak, "torque_mean_nm": m.mean}
