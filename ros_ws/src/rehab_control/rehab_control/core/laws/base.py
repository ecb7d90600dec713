"""What every control law takes and gives."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np


@dataclass
class LawInput:
    """One control step's inputs (SI units, joint order of the model)."""

    t: float
    q: np.ndarray          # measured position [rad]
    v: np.ndarray          # measured velocity [rad/s]
    qd: np.ndarray         # desired position
    vd: np.ndarray         # desired velocity
    ad: np.ndarray         # desired acceleration [rad/s^2]
    dt: float = 0.001
    # Interaction torque: the force the limb applies on the sensor, mapped to
    # the joints with the sensor frame's Jacobian transpose (tau_ext = J^T F).
    # None when the law has no force input this step; computed only for laws
    # that declare ``uses_force = True``.
    tau_ext: np.ndarray | None = None


class ControlLaw(Protocol):
    name: str
    #: the law takes the interaction torque (tau_ext): the controller waits
    #: for the force sensor's reading of every step
    uses_force: bool

    def compute(self, x: LawInput) -> np.ndarray:
        """Joint torque [N m] for this step."""

    def reset(self) -> None:
        """Forget internal state (integrators, adaptive weights)."""

    def carry_over(self, previous: ControlLaw) -> None:
        """Re-tuned (same law, new parameters): keep what `previous` learnt."""


class LawBase:
    """The optional abilities of a law, declared once with their defaults
    (every law of LAWS derives from it; no ``hasattr`` probes)."""

    uses_force: bool = False

    def carry_over(self, previous: ControlLaw) -> None:
        return None


def gain_vector(value, n: int, what: str) -> np.ndarray:
    """A scalar or per-joint gain as a length-n array (validated)."""
    g = np.asarray(value, dtype=float).reshape(-1)
    if g.size == 1:
        g = np.full(n, float(g[0]))
    if g.size != n:
        raise ValueError(f"{what} needs 1 or {n} values, got {g.size}")
    if not np.all(np.isfinite(g)) or np.any(g < 0):
        raise ValueError(f"{what} must be finite and non-negative, got {g.tolist()}")
    return g
