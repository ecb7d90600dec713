"""A claim's verdict over seeds from its per-seed margins (how far each
seed's compared quantity is past the claim's line, relative): it holds when
the mean margin is above the seeds' spread (their standard deviation), is a
tie within it, and fails below. One seed (or seeds that agree to the bit)
has no spread: then the sign decides, and a zero margin is a tie."""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rehab_studies.map_table import Verdict


def seeded_verdict(margins: Sequence[float], what: str) -> Verdict:
    a = np.asarray(margins, dtype=float)
    mean = float(a.mean())
    band = float(a.std(ddof=1)) if a.size > 1 else 0.0
    holds: bool | str = "tie" if abs(mean) <= band else bool(mean > 0)
    return {"holds": holds, "margin": mean, "band": band, "what": what}   # type: ignore[typeddict-item]
