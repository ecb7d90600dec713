"""Passivity-based adaptive control with an RBF model of the patient
(Slotine–Li; pehlivan2013 eqs. 16-29), for any number of DOF.

    x̃ = x − xd,  r = dx̃/dt + Λ x̃,  v = ẋd − Λ x̃,  a = ẍd          (17)
    F = Y(x, v, a) θ̂ − K_D r                                          (26)
    dθ̂/dt = −Γ⁻¹ Yᵀ r                                                 (23)

with the regressor of eq. 29 for n DOF (n × (2n + nN)):

    Y = [diag(a) | diag(v) | blockdiag(gᵀ, …, gᵀ)]

— the "simple models" I_a, I_v (inertia-like and velocity-like) plus N
Gaussian RBFs g_k = exp(−‖x − μ_k‖² / 2σ²) (eq. 27) spread over the
workspace, one copy per DOF; θ = b − h lumps the robot's parameters and the
patient's ability and effort (eqs. 19-21). pehlivan2013 works in the task
space of the RiceWrist; here x is the joint space of the robot model (for
the 1-DOF wrist flexion/extension they coincide). The paper does not give Λ,
K_D, Γ or σ: they are parameters, tuned once on the nominal case (the
paper's 0.6° target). Γ⁻¹ is diagonal, one gain per block. The RBF centres
form a regular grid over [rbf_min, rbf_max] per joint (N = rbf_count per
DOF, 80 by default as in the paper; for n > 1 the grid has
ceil(N^(1/n)) points per axis, trimmed to N). Integration: explicit Euler.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from rehab_contracts.params import setting
from rehab_contracts.robot_model import RobotModel
from rehab_control.core.laws.base import LawBase, LawInput, gain_vector
from rehab_control.core.laws.gains import LawSettings


@dataclass(frozen=True)
class SlotineLiRBFSettings(LawSettings):
    """Λ, K_D, Γ⁻¹ and the RBF grid of pehlivan2013 eqs. 16-29 (the paper gives N = 80 only)."""

    sl_lambda: tuple[float, ...] = setting((10.0,), "Slotine-Li Λ per joint [1/s] (pehlivan2013: not given)",
                                           0.0, 1e4)
    sl_kd: tuple[float, ...] = setting((1.0,), "Slotine-Li K_D per joint [N m s/rad] (pehlivan2013: not given)",
                                       0.0, 1e6)
    sl_gamma_a: float = setting(0.1, "Slotine-Li Γ⁻¹ of the inertia-like block I_a", 0.0, 1e9)
    sl_gamma_v: float = setting(0.1, "Slotine-Li Γ⁻¹ of the velocity-like block I_v", 0.0, 1e9)
    sl_gamma_rbf: float = setting(5.0, "Slotine-Li Γ⁻¹ of the patient RBF block", 0.0, 1e9)
    sl_rbf_count: int = setting(80, "Gaussian RBFs per DOF (pehlivan2013: 80)", 1, 100000)
    sl_rbf_sigma: float = setting(0.05, "RBF smoothing constant σ [rad] (pehlivan2013: not given)", 1e-6, 1e3)
    sl_rbf_min: tuple[float, ...] = setting((-0.4,), "RBF centres from (per joint) [rad]", -1e3, 1e3)
    sl_rbf_max: tuple[float, ...] = setting((0.4,), "RBF centres to (per joint) [rad]", -1e3, 1e3)
    sl_theta_bound: float = setting(1000.0, "bound on every adapted parameter", 1e-9, 1e12)


def rbf_grid(lower: np.ndarray, upper: np.ndarray, count: int) -> np.ndarray:
    """`count` centres on a regular grid over the box [lower, upper] (count × n)."""
    n = lower.size
    per_axis = max(1, math.ceil(count ** (1.0 / n) - 1e-9))
    axes = [np.linspace(lo, hi, per_axis) if per_axis > 1 else np.array([(lo + hi) / 2])
            for lo, hi in zip(lower, upper, strict=False)]
    grid = np.array(list(itertools.product(*axes)), dtype=float)
    if grid.shape[0] > count:  # keep an evenly spread subset
        grid = grid[np.round(np.linspace(0, grid.shape[0] - 1, count)).astype(int)]
    return grid


class SlotineLiRBFLaw(LawBase):
    name = "slotine_li_rbf"
    Settings = SlotineLiRBFSettings

    def __init__(self, model: RobotModel, settings: SlotineLiRBFSettings | None = None) -> None:
        s = settings or SlotineLiRBFSettings()
        self.settings = s
        lam, kd, gamma_a, gamma_v, gamma_rbf = s.sl_lambda, s.sl_kd, s.sl_gamma_a, s.sl_gamma_v, s.sl_gamma_rbf
        rbf_count, rbf_sigma, rbf_min, rbf_max = s.sl_rbf_count, s.sl_rbf_sigma, s.sl_rbf_min, s.sl_rbf_max
        theta_bound = s.sl_theta_bound
        self.model = model
        n = model.nq
        self.n = n
        self.lam = gain_vector(lam, n, "sl_lambda")
        self.k_d = gain_vector(kd, n, "sl_kd")   # K_D
        if int(rbf_count) < 1:
            raise ValueError("sl_rbf_count must be at least 1")
        if not np.isfinite(rbf_sigma) or rbf_sigma <= 0:
            raise ValueError(f"sl_rbf_sigma must be positive, got {rbf_sigma}")
        lo = np.broadcast_to(np.asarray(rbf_min, dtype=float), (n,)).copy()
        hi = np.broadcast_to(np.asarray(rbf_max, dtype=float), (n,)).copy()
        if np.any(lo >= hi):
            raise ValueError("sl_rbf_min must be below sl_rbf_max on every joint")
        self.centers = rbf_grid(lo, hi, int(rbf_count))
        self.n_rbf = self.centers.shape[0]
        self.sigma = float(rbf_sigma)
        ga = gain_vector(gamma_a, 1, "sl_gamma_a")[0]
        gv = gain_vector(gamma_v, 1, "sl_gamma_v")[0]
        gr = gain_vector(gamma_rbf, 1, "sl_gamma_rbf")[0]
        # Γ⁻¹, diagonal: one gain for each block of θ.
        self.gamma_inv = np.concatenate([np.full(n, ga), np.full(n, gv), np.full(n * self.n_rbf, gr)])
        self.theta_bound = float(theta_bound)
        self.theta = np.zeros(2 * n + n * self.n_rbf)

    @property
    def regressor_width(self) -> int:
        return self.theta.size

    def rbf(self, x: np.ndarray) -> np.ndarray:
        d = self.centers - x[None, :]
        return np.exp(-np.einsum("ij,ij->i", d, d) / (2.0 * self.sigma ** 2))

    def regressor(self, x: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Y of eq. 29: n × (2n + n N)."""
        n, g = self.n, self.rbf(x)
        y = np.zeros((n, self.theta.size))
        idx = np.arange(n)
        y[idx, idx] = a
        y[idx, n + idx] = v
        for i in range(n):
            y[i, 2 * n + i * self.n_rbf: 2 * n + (i + 1) * self.n_rbf] = g
        return y

    def compute(self, x: LawInput) -> np.ndarray:
        e = x.q - x.qd
        r = (x.v - x.vd) + self.lam * e
        v = x.vd - self.lam * e
        y = self.regressor(x.q, v, x.ad)
        tau = y @ self.theta - self.k_d * r
        self.theta = np.clip(self.theta - self.gamma_inv * (y.T @ r) * x.dt, -self.theta_bound, self.theta_bound)
        return tau

    def reset(self) -> None:
        self.theta[:] = 0.0
