"""One sample of a reference stream (step k's desired q, q̇, q̈ and how it was made)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class ReferenceSample:
    step: int
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    method: int          # rehab_msgs/Reference METHOD_* value (rehab_contracts.codes.Method)
    clamped: bool = False
    repetition: int = 0  # repetition of the plan (0-based)
