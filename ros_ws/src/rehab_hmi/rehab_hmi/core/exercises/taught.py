"""A stored teaching (akdogan2011 section 5.6) as the replay and reactive
therapies use it: the taught motion, sampled in time, its range, and the force
limit it sets ("the RM stops and the position is initialized when the limits
of force values are reached"): ``force_limit_margin`` x the taught maximum
force (at least ``min_taught_force_n``), never above the device's limit
(rules ``robototherapy``).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from rehab_hmi.core.exercise_plan import ExerciseSpec
from rehab_hmi.core.rules import DEG


@dataclass
class TaughtMotion:
    t: np.ndarray                    # [s]
    q: np.ndarray                    # [rad]
    force_limit_n: float
    speed_window_s: float            # the half-width of the central difference the taught speed is taken over

    @classmethod
    def from_teaching(cls, teaching: dict[str, Any], spec: ExerciseSpec,
                      taught_max_force_n: float | None = None) -> "TaughtMotion":
        rt = spec.rules.data["robototherapy"]
        mf = taught_max_force_n if taught_max_force_n is not None else float(np.max(np.abs(teaching["f_n"])))
        limit = min(spec.force_limit_n, rt["force_limit_margin"] * max(mf, rt["min_taught_force_n"]))
        return cls(np.asarray(teaching["t"], dtype=float), np.asarray(teaching["q_deg"], dtype=float) * DEG,
                   limit, float(rt["taught_speed_window_s"]))

    @property
    def start(self) -> float:
        return float(self.q[0])

    @property
    def end(self) -> float:
        return float(self.q[-1])

    @property
    def period(self) -> float:
        return float(self.t[-1] - self.t[0])

    @property
    def limits(self) -> tuple[float, float]:
        return float(self.q.min()), float(self.q.max())

    def sample(self, t: float) -> tuple[float, float]:
        """(q, q̇) of the taught motion `t` after its start (clamped to it)."""
        tt, q = self.t, self.q
        period = tt[-1] - tt[0]
        if period <= 0:
            return float(q[0]), 0.0
        u = min(max(t, 0.0), period) + tt[0]
        qv = float(np.interp(u, tt, q))
        h = self.speed_window_s
        vv = float((np.interp(min(u + h, tt[-1]), tt, q) - np.interp(max(u - h, tt[0]), tt, q)) / (2 * h))
        return qv, vv
