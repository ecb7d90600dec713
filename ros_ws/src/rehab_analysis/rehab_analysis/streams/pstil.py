"""``/rehab/pstil``: pan2013's ρ_max and the share of samples per disturbance level."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, TypedDict

import numpy as np
from numpy.typing import NDArray

from rehab_analysis.streaming import RunningStats
from rehab_contracts.codes import PSTIL_LEVELS

__all__ = ["PstilResult", "PstilStats", "PstilSummary"]


class PstilSummary(TypedDict):
    """:class:`PstilResult` as JSON."""

    samples: int
    rho_max_peak: float | None
    rho_max_mean: float | None
    share: dict[str, float]


@dataclass(frozen=True)
class PstilResult:
    samples: int
    rho_max_peak: float | None
    rho_max_mean: float | None
    #: PSTIL_LEVELS name -> share of the samples
    share: dict[str, float]

    def to_dict(self) -> PstilSummary:
        return {"samples": self.samples, "rho_max_peak": self.rho_max_peak, "rho_max_mean": self.rho_max_mean,
                "share": dict(self.share)}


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
        return PstilResult(self.n, self.rho_max.peak, self.rho_max.mean,
                           {PSTIL_LEVELS[k]: float(self.levels[k]) / self.n for k in range(3)})
