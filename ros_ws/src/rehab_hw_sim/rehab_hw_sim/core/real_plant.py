"""The zhang2011 "real" plant (docs/papers.md "zhang2011").

The controller uses the nominal model M0, V0, G0; the plant it drives has
M, V, G each 20 % less (scales 0.8) plus viscous friction F = k_r q̇ with
k_r = 1.2 N m s/rad:

    (s_M M0(q)) q̈ + s_C V0(q, q̇) q̇ + s_G G0(q) + k_r q̇ = τ.

The nominal terms come from the Pinocchio model of the URDF, which reproduces
M0, V0 q̇ and G0 of zhang2011 to round-off.
"""
from __future__ import annotations

import math

import numpy as np

from rehab_contracts.robot_model import RobotModel


def _positive_scale(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(f"{name} must be a finite number > 0, got {value}")
    return value


class RealPlant:
    """Scaled rigid-body dynamics plus viscous friction around a :class:`RobotModel`.

    Args:
        model: nominal robot model (M0, V0, G0 of zhang2011 for the leg URDF).
        mass_scale: factor on M(q) (zhang2011: 0.8).
        coriolis_scale: factor on C(q, q̇) q̇ (zhang2011: 0.8).
        gravity_scale: factor on g(q) (zhang2011: 0.8).
        viscous_friction: k_r [N m s/rad], scalar or one value per joint
            (zhang2011: 1.2).

    Raises:
        ValueError: non-positive or non-finite scales; negative, non-finite or
            wrongly-sized friction.
    """

    def __init__(
        self,
        model: RobotModel,
        mass_scale: float = 0.8,
        coriolis_scale: float = 0.8,
        gravity_scale: float = 0.8,
        viscous_friction: float | np.ndarray = 1.2,
    ) -> None:
        self.model = model
        self.mass_scale = _positive_scale("mass_scale", mass_scale)
        self.coriolis_scale = _positive_scale("coriolis_scale", coriolis_scale)
        self.gravity_scale = _positive_scale("gravity_scale", gravity_scale)
        kr = np.asarray(viscous_friction, dtype=float)
        if kr.ndim == 0:
            kr = np.full(model.nq, float(kr))
        if kr.shape != (model.nq,):
            raise ValueError(
                f"viscous_friction must be a scalar or have {model.nq} entries, got shape {kr.shape}"
            )
        if not np.all(np.isfinite(kr)) or np.any(kr < 0.0):
            raise ValueError(f"viscous_friction must be finite and >= 0, got {kr.tolist()}")
        self.viscous_friction: np.ndarray = kr

    def acceleration(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """q̈ = (s_M M)⁻¹ (τ − s_C C(q, q̇) q̇ − s_G g(q) − k_r q̇).

        When the three scales are equal (zhang2011: 0.8 each) this is the
        nominal model's forward dynamics of (τ − k_r q̇)/s: one ABA call.
        """
        if self.mass_scale == self.coriolis_scale == self.gravity_scale:
            q, v, tau = (np.asarray(a, dtype=float).tolist() for a in (q, v, tau))
            return np.array(self.acceleration_floats(q, v, tau))
        q = np.asarray(q, dtype=float)
        v = np.asarray(v, dtype=float)
        m = self.model.mass_matrix(q)
        grav = self.model.gravity(q)
        cor = self.model.nonlinear_effects(q, v) - grav
        rhs = (
            np.asarray(tau, dtype=float)
            - self.coriolis_scale * cor
            - self.gravity_scale * grav
            - self.viscous_friction * v
        )
        return np.linalg.solve(self.mass_scale * m, rhs)

    def acceleration_floats(self, q: list[float], v: list[float], tau: list[float]) -> list[float]:
        """:meth:`acceleration` on lists of floats (what the plant's RK4 steps with).

        With equal scales, (τ − k_r q̇)/s is formed joint by joint in floats (the
        same operations as the array expression, without numpy's per-call cost).
        """
        s = self.mass_scale
        if not s == self.coriolis_scale == self.gravity_scale:
            return self.acceleration(np.array(q), np.array(v), np.array(tau)).tolist()
        kr = self.viscous_friction.tolist()
        tau_eff = [(tau[j] - kr[j] * v[j]) / s for j in range(len(v))]
        return self.model.forward_dynamics(np.array(q), np.array(v), np.array(tau_eff)).tolist()
