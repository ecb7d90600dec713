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
W̃ = W* − Ŵ (docs/papers.md). The k1 term is the paper's leakage; on top of it
every weight is clipped to ±weight_bound (documented bound, default 1e3) so
a long saturation cannot wind the network up. Integration: explicit Euler at
the control period.

The per-step arithmetic is in plain floats, one line per equation: for 2n = 4
states and 4 neurons a numpy call costs more than the arithmetic it does.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from operator import mul

import numpy as np
from scipy.linalg import solve_continuous_lyapunov

from rehab_contracts.params import setting
from rehab_contracts.robot_model import RobotModel
from rehab_control.core.laws.base import LawBase, LawInput, gain_vector
from rehab_control.core.laws.gains import PDGains


def lyapunov_p(kp: np.ndarray, kv: np.ndarray, q: float) -> np.ndarray:
    """P solving P A + Aᵀ P = −Q for the PD error dynamics (zhang2011 eq. 19)."""
    n = kp.size
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-np.diag(kp), -np.diag(kv)]])
    # scipy solves A X + X Aᵀ = Q': with A -> Aᵀ this is Aᵀ P + P A = −Q.
    p = solve_continuous_lyapunov(a.T, -q * np.eye(2 * n))
    return 0.5 * (p + p.T)


@dataclass(frozen=True)
class RBFComputedTorqueSettings(PDGains):
    """Kp, Kv of eq. 16 and the RBF network of zhang2011 eqs. 14-20."""

    rbf_centers: tuple[float, ...] = setting((-4.0, -2.0, 0.0, 2.0), "zhang2011 RBF centres c_j (each [c_j]*2n)",
                                             -1e3, 1e3)
    rbf_width: float = setting(5.0, "zhang2011 RBF width b_j", 1e-6, 1e6)
    rbf_gamma: float = setting(100.0, "zhang2011 adaptation gain gamma", 0.0, 1e9)
    rbf_k1: float = setting(0.001, "zhang2011 leakage k1", 0.0, 1e3)
    rbf_q: float = setting(60.0, "zhang2011 Lyapunov Q = q I", 1e-9, 1e9)
    rbf_weight_bound: float = setting(1000.0, "bound on every RBF weight (on top of the k1 leakage)", 1e-9, 1e12)


class RBFComputedTorqueLaw(LawBase):
    name = "computed_torque_rbf"
    Settings = RBFComputedTorqueSettings

    def __init__(self, model: RobotModel, settings: RBFComputedTorqueSettings | None = None) -> None:
        s = settings or RBFComputedTorqueSettings()
        self.settings = s
        centers, width, gamma, k1, q, weight_bound = (s.rbf_centers, s.rbf_width, s.rbf_gamma, s.rbf_k1, s.rbf_q,
                                                      s.rbf_weight_bound)
        self.model = model
        n = model.nq
        self.kp = gain_vector(s.kp, n, "kp")
        self.kv = gain_vector(s.kv, n, "kv")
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
        self._c = c.tolist()
        self._pb_cols = self.PB.T.tolist()           # column i of P B
        self._w = [[0.0] * c.size for _ in range(n)]  # Ŵᵀ: row i = joint i, one weight per neuron
        self._f_hat = [0.0] * n

    @property
    def W(self) -> np.ndarray:
        """Ŵ (neurons × n), a copy."""
        return np.array(self._w).T.copy()

    @W.setter
    def W(self, value: np.ndarray) -> None:
        self._w = np.array(value, dtype=float).reshape(len(self._c), self.kp.size).T.tolist()

    @property
    def f_hat(self) -> np.ndarray:
        """f̂ of the last step (n,)."""
        return np.array(self._f_hat)

    def features(self, x: np.ndarray) -> np.ndarray:
        """φ(x) (14) for one state x = [e; ė]."""
        return np.array(self._features(np.asarray(x, dtype=float).tolist()))

    def _features(self, x: list[float]) -> list[float]:
        # every centre has equal components, c_j = [c, …, c]: ‖x − c_j‖² = Σx² − 2c Σx + 2n c²
        sx, sxx, m, two_b2 = sum(x), sum(map(mul, x, x)), len(x), 2.0 * self.width ** 2
        return [math.exp(-(sxx - 2.0 * c * sx + m * c * c) / two_b2) for c in self._c]

    def compute(self, x: LawInput) -> np.ndarray:
        q, qd, v, vd, ad = [np.asarray(a, dtype=float).tolist() for a in (x.q, x.qd, x.v, x.vd, x.ad)]
        joints = range(len(q))
        kp, kv, w = self.kp.tolist(), self.kv.tolist(), self._w
        e = [q[i] - qd[i] for i in joints]
        de = [v[i] - vd[i] for i in joints]
        xe = e + de                                                                     # x = [e; ė]
        phi = self._features(xe)                                                        # (14)
        f_hat = [sum(map(mul, w[i], phi)) for i in joints]                             # (15) f̂ = Ŵᵀ φ
        a = [ad[i] - kv[i] * de[i] - kp[i] * e[i] - f_hat[i] for i in joints]
        tau = self.model.inverse_dynamics(x.q, x.v, np.array(a))                        # (16) M0 a + V0 q̇ + G0
        # (20), explicit Euler over the period, then the bound: Ŵ += dt (γ φ xᵀPB − k1 γ ‖x‖ Ŵ)
        leak = self.k1 * self.gamma * math.sqrt(sum(map(mul, xe, xe)))
        g, bound, dt = self.gamma, self.weight_bound, x.dt
        for i in joints:
            wi, g_xpb = w[i], g * sum(map(mul, xe, self._pb_cols[i]))                   # γ (xᵀ P B)_i
            for j in range(len(wi)):
                wij = wi[j] + (phi[j] * g_xpb - leak * wi[j]) * dt
                wi[j] = -bound if wij < -bound else bound if wij > bound else wij
        self._f_hat = f_hat
        return tau

    def carry_over(self, previous) -> None:
        """Re-tuning keeps what the network learnt (Ŵ of eq. 20)."""
        if isinstance(previous, RBFComputedTorqueLaw) and previous.W.shape == self.W.shape:
            self.W = previous.W.copy()

    def reset(self) -> None:
        n = self.kp.size
        self._w = [[0.0] * len(self._c) for _ in range(n)]
        self._f_hat = [0.0] * n
