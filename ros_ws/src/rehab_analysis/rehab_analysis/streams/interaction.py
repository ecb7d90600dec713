"""``/rehab/interaction``: measured vs static pressing force, voluntary force, assist/resist share.

(Its per-joint torques — robot torque and the estimated voluntary torque —
are in :mod:`rehab_analysis.streams.torques`.)
"""
from __future__ import annotations

from typing import Any, TypedDict

import numpy as np
from numpy.typing import NDArray

from rehab_analysis.streaming import RunningStats
from rehab_contracts.codes import INTERACTION_MODES

__all__ = ["InteractionResult", "InteractionStats"]


class InteractionResult(TypedDict):
    """Forces [N] of the interaction stream and the share of samples per mode (a JSON object as it is)."""

    samples: int
    measured_force_peak_n: float | None
    measured_force_mean_n: float | None
    static_force_mean_n: float | None
    voluntary_force_peak_n: float | None
    voluntary_force_mean_n: float | None
    #: INTERACTION_MODES name -> share of the samples
    share: dict[str, float]

class InteractionStats:
    def __init__(self) -> None:
        self.measured = RunningStats()
        self.static = RunningStats()
        self.vforce = RunningStats()
        self.modes = np.zeros(3, dtype=np.int64)
        self.n = 0

    def add(self, vforce: NDArray[Any], static: NDArray[Any], measured: NDArray[Any], mode: NDArray[Any]) -> NDArray[np.float64]:
        """Voluntary force (n, 3) [N], static and measured pressing force (n,) [N], mode (n,);
        returns |voluntary force| per row."""
        self.n += len(mode)
        fv = np.asarray(np.linalg.norm(vforce, axis=1), dtype=np.float64)
        self.vforce.add(fv)
        self.static.add(static)
        self.measured.add(measured)
        m = np.asarray(mode, dtype=np.int64)
        self.modes += np.bincount(np.clip(m, 0, 2), minlength=3)[:3]
        return fv

    def result(self) -> InteractionResult | None:
        """None without samples."""
        if not self.n:
            return None
        total = int(self.modes.sum()) or 1
        return {"samples": self.n, "measured_force_peak_n": self.measured.peak,
                "measured_force_mean_n": self.measured.mean, "static_force_mean_n": self.static.mean,
                "voluntary_force_peak_n": self.vforce.peak, "voluntary_force_mean_n": self.vforce.mean,
                "share": {INTERACTION_MODES[k]: float(self.modes[k]) / total for k in range(3)}}
