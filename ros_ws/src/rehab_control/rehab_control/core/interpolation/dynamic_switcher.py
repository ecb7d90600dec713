"""pan2013's dynamic strategy: which interpolation method, from the PSTIL.

LSPB by default, linear under small disturbance, pulse linear under large
(pan2013 §III.B). The paper gives no thresholds; ours are:

1. :class:`LevelClassifier` (in the PSTIL evaluator): the disturbance level
   from ρ_max with two Schmitt triggers. The level rises to *small* when
   ρ ≥ ``rho_small`` and to *large* when ρ ≥ ``rho_large``; it falls back
   only when ρ drops below the threshold minus ``rho_hysteresis``. The
   thresholds are fixed once on a calibration seed (docs/pan2013.md).
2. :class:`MethodSwitcher` (in the interpolator): the method of the highest
   level seen during the last ``dwell_s`` seconds. A rise switches at once (a
   disturbance needs the response now), a fall only after the level has
   stayed lower for ``dwell_s``, so the method cannot chatter faster than the
   dwell.
3. :class:`BumplessOffset`: at a switch the new method's reference starts
   from the old one's position, velocity and acceleration, and the
   difference decays to zero along a quintic over ``method_switch_s``: a
   switch adds no step to the reference (0 = switch hard).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from rehab_contracts.codes import PstilLevel

LEVEL_NONE, LEVEL_SMALL, LEVEL_LARGE = PstilLevel.NONE, PstilLevel.SMALL, PstilLevel.LARGE


@dataclass
class LevelClassifier:
    """Disturbance level (0 none, 1 small, 2 large) from ρ, with hysteresis."""

    rho_small: float
    rho_large: float
    rho_hysteresis: float = 0.0
    small_on: bool = False
    large_on: bool = False

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rho_small) and math.isfinite(self.rho_large)):
            raise ValueError("rho thresholds must be finite")
        if not self.rho_small <= self.rho_large:
            raise ValueError(f"rho_small ({self.rho_small}) must not be above rho_large ({self.rho_large})")
        if not self.rho_hysteresis >= 0:
            raise ValueError("rho_hysteresis must be >= 0")

    def update(self, rho: float) -> int:
        self.small_on = rho >= self.rho_small or (self.small_on and rho >= self.rho_small - self.rho_hysteresis)
        self.large_on = rho >= self.rho_large or (self.large_on and rho >= self.rho_large - self.rho_hysteresis)
        return LEVEL_LARGE if self.large_on else LEVEL_SMALL if self.small_on else LEVEL_NONE

    def classify(self, rho: np.ndarray) -> np.ndarray:
        """The same as calling :meth:`update` on each value from a fresh
        classifier, vectorised (for calibration sweeps)."""
        rho = np.asarray(rho, dtype=float)
        return schmitt(rho, self.rho_small, self.rho_hysteresis) + schmitt(rho, self.rho_large, self.rho_hysteresis)


def schmitt(x: np.ndarray, on: float, hysteresis: float) -> np.ndarray:
    """1 from a sample with x ≥ on until the next with x < on − hysteresis, else 0."""
    x = np.asarray(x, dtype=float)
    idx = np.arange(x.size)
    up = np.where(x >= on, idx, -1)
    down = np.where(x < on - hysteresis, idx, -1)
    last_up = np.maximum.accumulate(up)
    last_down = np.maximum.accumulate(down)
    return (last_up > last_down).astype(int) | (x >= on).astype(int)


@dataclass
class MethodSwitcher:
    """Method of the highest level seen within the last ``dwell_s`` (hold-max)."""

    methods: tuple[str, str, str] = ("lspb", "linear", "pulse_linear")
    dwell_s: float = 0.5
    last_seen: list[float] = field(default_factory=lambda: [-math.inf, -math.inf, -math.inf])

    def __post_init__(self) -> None:
        if len(self.methods) != 3:
            raise ValueError("the dynamic strategy needs three methods: none, small, large")
        if not self.dwell_s >= 0:
            raise ValueError("dwell_s must be >= 0")

    def update(self, t: float, level: int) -> str:
        """The method for time ``t`` given the level observed for it."""
        level = 0 if level < 0 else 2 if level > 2 else int(level)
        self.last_seen[level] = t
        current = 0
        for lv in (2, 1):
            if t - self.last_seen[lv] < self.dwell_s - 1e-12 or self.last_seen[lv] == t:
                current = lv
                break
        return self.methods[current]

    def level_sequence(self, levels: np.ndarray, dt: float) -> np.ndarray:
        """Vectorised :meth:`update` over a level sequence at period ``dt``
        (the level in force at each sample)."""
        from scipy.ndimage import maximum_filter1d

        levels = np.asarray(levels, dtype=int)
        w = max(1, int(round(self.dwell_s / dt)))
        # hold-max over the window [k - w + 1, k]
        return maximum_filter1d(levels, size=w, origin=(w - 1) // 2, mode="nearest") if w > 1 else levels


class BumplessOffset:
    """An offset d(s) decaying from (d0, ḋ0, d̈0) to 0 in ``duration_s`` along a quintic."""

    def __init__(self, n: int, duration_s: float) -> None:
        self.duration_s = float(duration_s)
        self.coef: np.ndarray | None = None   # (6, n), lowest order first
        self.t0 = 0.0
        self.n = n
        z = np.zeros(n)
        z.flags.writeable = False
        self._zero = (z, z, z)

    @property
    def active(self) -> bool:
        return self.coef is not None

    def start(self, t0: float, d0: np.ndarray, v0: np.ndarray, a0: np.ndarray) -> None:
        if self.duration_s <= 0:
            self.coef = None
            return
        h = self.duration_s
        c = np.zeros((6, self.n))
        c[0], c[1], c[2] = d0, v0, 0.5 * a0
        m = np.array([[h ** 3, h ** 4, h ** 5], [3 * h ** 2, 4 * h ** 3, 5 * h ** 4], [6 * h, 12 * h ** 2, 20 * h ** 3]])
        rhs = -np.vstack((c[0] + c[1] * h + c[2] * h * h, c[1] + 2 * c[2] * h, 2 * c[2]))
        c[3:] = np.linalg.solve(m, rhs)
        self.coef, self.t0 = c, t0

    def value(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(d, ḋ, d̈) at time t; zeros (read-only, shared) when no switch is decaying."""
        if self.coef is None:
            return self._zero
        s = t - self.t0
        if s >= self.duration_s:
            self.coef = None
            return self._zero
        c = self.coef
        p = np.array([1.0, s, s ** 2, s ** 3, s ** 4, s ** 5])
        dp = np.array([0.0, 1.0, 2 * s, 3 * s ** 2, 4 * s ** 3, 5 * s ** 4])
        ddp = np.array([0.0, 0.0, 2.0, 6 * s, 12 * s ** 2, 20 * s ** 3])
        return p @ c, dp @ c, ddp @ c
