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


def check_teaching(teaching: Any, taught_max_force_n: Any = None) -> None:
    """A stored teaching as the replay and reactive therapies need it, else ValueError with the reason:
    ``t`` [s], ``q_deg`` and ``f_n`` of one length (at least one sample), finite, ``t`` increasing; a given
    maximum force finite and not negative."""
    if not isinstance(teaching, dict):
        raise ValueError("the teaching must be a JSON object with t, q_deg and f_n")
    arrays = {}
    for key in ("t", "q_deg", "f_n"):
        try:
            a = np.asarray(teaching[key], dtype=float)
        except KeyError:
            raise ValueError(f"the teaching lacks {key}") from None
        except (TypeError, ValueError):
            raise ValueError(f"the teaching's {key} must be a list of numbers") from None
        if a.ndim != 1 or a.size == 0 or not np.all(np.isfinite(a)):
            raise ValueError(f"the teaching's {key} must be a non-empty list of finite numbers")
        arrays[key] = a
    if not arrays["t"].size == arrays["q_deg"].size == arrays["f_n"].size:
        raise ValueError("the teaching's t, q_deg and f_n must have one length")
    if np.any(np.diff(arrays["t"]) <= 0):
        raise ValueError("the teaching's t must increase")
    if taught_max_force_n is not None:
        ok = isinstance(taught_max_force_n, (int, float)) and not isinstance(taught_max_force_n, bool)
        if not ok or not np.isfinite(taught_max_force_n) or taught_max_force_n < 0:
            raise ValueError(f"the teaching's max_force_n must be a finite force >= 0, got {taught_max_force_n!r}")


@dataclass
class TaughtMotion:
    t: np.ndarray                    # [s]
    q: np.ndarray                    # [rad]
    force_limit_n: float
    speed_window_s: float            # the half-width of the central difference the taught speed is taken over

    @classmethod
    def from_teaching(cls, teaching: dict[str, Any], spec: ExerciseSpec,
                      taught_max_force_n: float | None = None) -> "TaughtMotion":
        check_teaching(teaching, taught_max_force_n)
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
