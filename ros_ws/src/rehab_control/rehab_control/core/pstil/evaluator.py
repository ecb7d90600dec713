"""The PSTIL evaluator's per-step computation (pan2013 §II), without ROS.

Per joint, from the position error e_p = q − q_ref and velocity error
e_v = q̇ − q̇_ref of each step:

1. eq. 1 features over the last n samples: f_ep, f_ev (sliding standard
   deviations) and the position error's range r = e_max − e_min (eq. 2's
   f(e_max, e_min));
2. eq. 2 and the scaling into the paper's domains (affine, clipped):
       χp = lo_p + s_p (f_ep + k_p r),   χv = lo_v + s_v (f_ev + k_v r)
   so a perfectly steady error is χ = lo (fully NZ) and a raw value of
   (hi − lo)/s reaches the top of the domain. k_p, k_v (the paper's ratios)
   and the scales s_p, s_v are not given: k_p, k_v are our choice, s_p, s_v
   are fixed once on a calibration seed (docs/pan2013.md);
3. Mamdani inference over Table 1 and centroid defuzzification: ρ per joint;
4. the level (none/small/large) from ρ_max = max over joints with the
   thresholds and hysteresis of
   :class:`~rehab_control.core.interpolation.dynamic_switcher.LevelClassifier`.

:meth:`PstilEvaluator.update` takes the errors of step k and returns the
PSTIL of step k+1 (eq. 1: the feature of step k+1 uses samples k+1−n … k).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rehab_control.core.interpolation.dynamic_switcher import LevelClassifier
from rehab_control.core.pstil.fuzzy import FuzzyPstil
from rehab_control.core.pstil.pstil_features import SlidingFeatures


@dataclass
class PstilSample:
    step: int
    position_feature: np.ndarray
    velocity_feature: np.ndarray
    error_range: np.ndarray
    chi_p: np.ndarray
    chi_v: np.ndarray
    rho: np.ndarray
    rho_max: float
    level: int


@dataclass
class PstilSettings:
    window: int = 10                    # pan2013: n = 10
    k_p: float = 0.3                    # eq. 2 ratio (not given)
    k_v: float = 10.0                   # eq. 2 ratio [1/s] (not given)
    chi_p_scale: float = 1.0            # [1/rad] calibrated
    chi_v_scale: float = 1.0            # [s/rad] calibrated
    chi_p_domain: tuple[float, float] = (-0.1, 1.0)
    chi_v_domain: tuple[float, float] = (-0.2, 1.2)
    rho_domain: tuple[float, float] = (0.0, 1.0)
    resolution: int = 201
    rho_small: float = 0.3
    rho_large: float = 0.6
    rho_hysteresis: float = 0.02

    @classmethod
    def from_params(cls, p: dict) -> "PstilSettings":
        return cls(window=int(p["window"]), k_p=float(p["k_p"]), k_v=float(p["k_v"]),
                   chi_p_scale=float(p["chi_p_scale"]), chi_v_scale=float(p["chi_v_scale"]),
                   chi_p_domain=(float(p["chi_p_min"]), float(p["chi_p_max"])),
                   chi_v_domain=(float(p["chi_v_min"]), float(p["chi_v_max"])),
                   rho_domain=(float(p["rho_min"]), float(p["rho_max"])), resolution=int(p["resolution"]),
                   rho_small=float(p["rho_small"]), rho_large=float(p["rho_large"]),
                   rho_hysteresis=float(p["rho_hysteresis"]))


class PstilEvaluator:
    def __init__(self, n_joints: int, settings: PstilSettings | None = None) -> None:
        self.s = settings or PstilSettings()
        if self.s.chi_p_scale < 0 or self.s.chi_v_scale < 0:
            raise ValueError("chi scales must be >= 0")
        self.n = int(n_joints)
        self.features = SlidingFeatures(self.n, self.s.window)
        self.fuzzy = FuzzyPstil(self.s.chi_p_domain, self.s.chi_v_domain, self.s.rho_domain, self.s.resolution)
        self.classifier = LevelClassifier(self.s.rho_small, self.s.rho_large, self.s.rho_hysteresis)

    def chi(self, f_ep: np.ndarray, f_ev: np.ndarray, rng: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        s = self.s
        (p_lo, p_hi), (v_lo, v_hi) = s.chi_p_domain, s.chi_v_domain
        # clipped to the domains (np.clip as minimum(maximum()), without its per-call overhead)
        chi_p = np.minimum(np.maximum(p_lo + s.chi_p_scale * (f_ep + s.k_p * rng), p_lo), p_hi)
        chi_v = np.minimum(np.maximum(v_lo + s.chi_v_scale * (f_ev + s.k_v * rng), v_lo), v_hi)
        return chi_p, chi_v

    def update(self, step: int, e_position: np.ndarray, e_velocity: np.ndarray) -> PstilSample:
        """Errors of step ``step`` in; the PSTIL of step ``step + 1`` out."""
        self.features.push(np.asarray(e_position, dtype=float), np.asarray(e_velocity, dtype=float))
        f_ep, f_ev, rng = self.features.features()
        chi_p, chi_v = self.chi(f_ep, f_ev, rng)
        if self.features.full:
            rho = np.array([self.fuzzy.rho(p, v) for p, v in zip(chi_p.tolist(), chi_v.tolist(), strict=True)])
            rho_max = float(rho.max())
        else:
            rho = np.full(self.n, self.s.rho_domain[0])
            rho_max = float(self.s.rho_domain[0])
        level = self.classifier.update(rho_max)
        return PstilSample(step + 1, f_ep, f_ev, rng, chi_p, chi_v, rho, rho_max, level)
