"""``/rehab/pstil``: pan2013's ρ_max and the share of samples per disturbance level."""
from __future__ import annotations

from typing import Any, TypedDict

import numpy as np
from numpy.typing import NDArray

from rehab_analysis.streaming import RunningStats
from rehab_contracts.codes import PSTIL_LEVELS

__all__ = ["PstilResult", "PstilStats"]


class PstilResult(TypedDict):
    """ρ_max figures of the PSTIL stream and the share of samples per level (a JSON object as it is)."""

    samples: int
    rho_max_peak: float | None
    rho_max_mean: float | None
    #: PSTIL_LEVELS name -> share of the samples
    share: dict[str, float]

class PstilStats:
    def __init__(self) -> None:
        self.rho_max = RunningStats()
        self.n = 0
        self.levels = np.zeros(3, dtype=np.int64)

    def add(self, rho_max: NDArray[Any], level: NDArray[np.int64]) -> None:
        """ρ_max in [0, 1] and the level (n,)."""
        self.n += level.size
        self.rho_max.add(rho_max)
        self.levels += np.bincount(np.clip(level, 0, 2), minlength=3)[:3]

    def result(self) -> PstilResult | None:
        """None without samples."""
        if not self.n:
            return None
        return {"samples": self.n, "rho_max_peak": self.rho_max.peak, "rho_max_mean": self.rho_max.mean,
                "share": {PSTIL_LEVELS[k]: float(self.levels[k]) / self.n for k in range(3)}}
