"""Computed torque with RBF compensation of the model error (zhang2011 eqs. 14-20).

    tau = M0 (q̈d − Kv ė − Kp e − f̂) + V0 q̇ + G0,   e = q − qd        (16)

(the paper prints V0 ṡ; read V0 q̇). The model error f enters the error
dynamics ẋ = A x + B (f − f̂) with x = [e; ė], A = [[0, I], [−Kp, −Kv]],
B = [0; I]. An RBF network estimates it:

    φ_j(x) = exp(−‖x − c_j‖² / (2 b_j²)),   f̂ = Ŵᵀ φ(x)               (14-15)

with 4 neurons, c_j = [c, c, c, c] for c in (−4, −2, 0, 2), b_j = 5. The
weights adapt by

    dŴ/dt = γ φ xᵀ P B − k1 γ ‖x‖ Ŵ                                    (20)

with P from P A + Aᵀ P = −Q, Q = 60 I, γ = 100, k1 = 0.001. The printed law
mixes sign conventions; this form follows from V = ½ xᵀ P x + ½γ ‖W̃‖² with
W̃ = W* − Ŵ (PAPERS.md). The k1 term is the paper's leakage; on top of it
every weight is clipped to ±weight_bound (documented bound, default 1e3) so
a long saturation cannot wind the network up. Integration: explicit Euler at
the control period.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.linalg import solve_continuous_lyapunov

from rehab_contracts.robot_model import RobotModel
from rehab_control.core.laws.base import LawInput, gain_vector


def lyapunov_p(kp: np.ndarray, kv: np.ndarray, q: float) -> np.ndarray:
    """P solving P A + Aᵀ P = −Q for the PD error dynamics (zhang2011 eq. 19)."""
    n = kp.size
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-np.diag(kp), -np.diag(kv)]])
    # scipy solves A X + X Aᵀ = Q': with A -> Aᵀ this is Aᵀ P + P A = −Q.
    p = solve_continuous_lyapunov(a.T, -q * np.eye(2 * n))
    return 0.5 * (p + p.T)


class RBFComputedTorqueLaw:
    name = "computed_torque_rbf"

    def __init__(self, model: RobotModel, kp=16.0, kv=8.0, centers=(-4.0, -2.0, 0.0, 2.0), width=5.0,
                 gamma=100.0, k1=0.001, q=60.0, weight_bound=1e3) -> None:
        self.model = model
        n = model.nq
        self.kp = gain_vector(kp, n, "kp")
        self.kv = gain_vector(kv, n, "kv")
        c = np.asarray(centers, dtype=float).reshape(-1)
        if c.size == 0:
            raise ValueError("rbf_centers needs at least one centre")
        for name, val in (("rbf_width", width), ("rbf_gamma", gamma), ("rbf_q", q), ("rbf_weight_bound", weight_bound)):
            if not np.isfinite(val) or val <= 0:
                raise ValueError(f"{name} must be positive, got {val}")
        if not np.isfinite(k1) or k1 < 0:
            raise ValueError(f"rbf_k1 must be non-negative, got {k1}")
        # centre j is the vector [c_j, ..., c_j] in R^{2n}
        self.centers = np.repeat(c[:, None], 2 * n, axis=1)
        self.width = float(width)
        self.gamma = float(gamma)
        self.k1 = float(k1)
        self.weight_bound = float(weight_bound)
        self.P = lyapunov_p(self.kp, self.kv, float(q))
        self.PB = self.P[:, n:]                      # P B with B = [0; I]
        self.W = np.zeros((c.size, n))
        self._two_b2 = 2.0 * self.width ** 2
        self.f_hat = np.zeros(n)

    @classmethod
    def from_params(cls, model: RobotModel, p) -> "RBFComputedTorqueLaw":
        return cls(model, p["kp"], p["kv"], p["rbf_centers"], p["rbf_width"], p["rbf_gamma"], p["rbf_k1"],
                   p["rbf_q"], p["rbf_weight_bound"])

    def features(self, x: np.ndarray) -> np.ndarray:
        d = x[None, :] - self.centers
        return np.exp(-np.einsum("ij,ij->i", d, d) / self._two_b2)

    def compute(self, x: LawInput) -> np.ndarray:
        e = x.q - x.qd
        de = x.v - x.vd
        xe = np.concatenate((e, de))
        phi = self.features(xe)
        self.f_hat = self.W.T @ phi
        a = x.ad - self.kv * de - self.kp * e - self.f_hat
        # M0 a + V0 q̇ + G0 of eq. 16 is the nominal model's inverse dynamics of a: one RNEA
        tau = self.model.inverse_dynamics(x.q, x.v, a)
        # Adaptation (eq. 20), explicit Euler over the period, then the bound (‖x‖ as np.linalg.norm).
        dW = self.gamma * np.multiply.outer(phi, xe @ self.PB) - self.k1 * self.gamma * math.sqrt(xe.dot(xe)) * self.W
        self.W = np.minimum(np.maximum(self.W + dW * x.dt, -self.weight_bound), self.weight_bound)
        return tau

    def reset(self) -> None:
        self.W[:] = 0.0
        self.f_hat[:] = 0.0
