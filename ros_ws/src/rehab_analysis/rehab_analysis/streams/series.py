"""Bounded, evenly thinned copies of a session's signals, for plots (``rehab report``)."""
from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from rehab_analysis.streaming import Decimator

__all__ = ["COLUMNS", "SeriesKeeper"]

#: column names per signal; ``wrench:<topic>`` signals have WRENCH_COLUMNS
COLUMNS: dict[str, tuple[str, ...]] = {
    "timeline": ("t", "q", "qd", "tau", "effort", "method"),
    "patient": ("t", "tau"),
    "interaction": ("t", "voluntary", "measured", "static", "vforce"),
    "pstil": ("t", "rho_max", "level"),
}
WRENCH_COLUMNS = ("t", "magnitude", "force")


class SeriesKeeper:
    """One :class:`~rehab_analysis.streaming.Decimator` per signal; does nothing when not ``enabled``."""

    def __init__(self, enabled: bool, capacity: int = 20000) -> None:
        self.enabled = enabled
        self.capacity = capacity
        self._dec: dict[str, Decimator] = {}

    def add(self, name: str, t_ns: NDArray[np.int64], *cols: NDArray[Any]) -> None:
        """Rows of signal ``name``: stamps [ns] and its other columns."""
        if self.enabled:
            self._dec.setdefault(name, Decimator(self.capacity)).add(t_ns, *cols)

    def result(self, origin_ns: int) -> dict[str, dict[str, NDArray[Any]]]:
        """Per signal: its columns (times ``t`` in s from ``origin_ns``) and the ``stride`` kept."""
        out: dict[str, dict[str, NDArray[Any]]] = {}
        for key, dec in self._dec.items():
            cols = dec.columns()
            if not cols:
                continue
            d = dict(zip(COLUMNS.get(key, WRENCH_COLUMNS), cols, strict=False))
            d["t"] = (d["t"] - origin_ns) * 1e-9
            d["stride"] = np.array(dec.stride)
            out[key] = d
        return out
