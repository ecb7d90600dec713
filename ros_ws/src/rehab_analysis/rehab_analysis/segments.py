"""pan2013's indices per segment of a session: disturbed and undisturbed.

A session's disturbed segment is the union of its disturbance episodes
[start, start + duration), each extended by ``tail_s`` of recovery (the
tracking error of an underdamped arm rings on after the disturbance stops);
the rest is undisturbed (pan2013 Table 2's "exclusive disturbance
segments"). Over the whole run and over each segment, per joint:

- MAE max |e| and SAE Σ|e| over the segment's samples (1 kHz), e = q − q_ref;
- MAT max |τ|, MART max |Δτ/Δt| over consecutive samples both in the
  segment, 0.1 s MART max |τ(t+0.1) − τ(t)|/0.1 over pairs within one run of
  it (the accumulators of :mod:`rehab_analysis.indices`, fed run by run);

and how often each interpolation method (rehab_msgs/Reference METHOD_*) was
in use. Plain numpy on arrays: :mod:`rehab_analysis.segment_report` reads them
from a bag, the reproduction from in-process runs.
"""
from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any, TypedDict

import numpy as np

from rehab_analysis.indices import TorqueIndices, TrackingIndices
from rehab_analysis.results import SegmentIndices, SegmentReport
from rehab_contracts.codes import METHOD_NAMES

_TOL = 1e-9


class TrackingPart(TypedDict):
    """MAE and SAE per joint [rad] over a segment, and its sample count."""

    mae_rad: list[float | None]
    sae_rad: list[float]
    samples: int


class TorquePart(TypedDict):
    """MAT [N m], MART and 0.1 s MART [N m/s] per joint over a segment."""

    mat_nm: list[float | None]
    mart_nm_s: list[float | None]
    mart_0p1s_nm_s: list[float | None]


def disturbed_mask(t: np.ndarray, episodes: Iterable[Mapping[str, Any]], tail_s: float = 0.5) -> np.ndarray:
    """True where a sample lies in an episode or in the ``tail_s`` after it."""
    t = np.asarray(t, dtype=float)
    mask = np.zeros(t.shape, dtype=bool)
    for ep in episodes:
        start = float(ep["start_s"])
        end = start + float(ep["duration_s"]) + float(tail_s)
        mask |= (t >= start - _TOL) & (t < end - _TOL)
    return mask


def runs(mask: np.ndarray) -> list[slice]:
    """The maximal runs of True in ``mask``, as slices."""
    m = np.asarray(mask, dtype=bool)
    edges = np.flatnonzero(np.diff(np.concatenate(([False], m, [False])).astype(np.int8)))
    return [slice(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def _joints(x: np.ndarray) -> int:
    return 1 if np.ndim(x) == 1 else int(np.shape(x)[1])


def tracking(e: np.ndarray, mask: np.ndarray | None = None) -> TrackingPart:
    """MAE and SAE per joint over the samples of ``mask`` (all when None)."""
    e = np.asarray(e, dtype=float)
    if mask is not None:
        e = e[np.asarray(mask, dtype=bool)]
    acc = TrackingIndices(_joints(e))
    acc.add(e)
    r = acc.result()
    return {"mae_rad": r.mae_rad, "sae_rad": [0.0 if x is None else x for x in r.sae_rad],
            "samples": int(e.shape[0])}


def torque(t: np.ndarray, tau: np.ndarray, mask: np.ndarray | None = None, window_s: float = 0.1) -> TorquePart:
    """MAT, MART and windowed MART per joint, within ``mask`` (all when None).

    Each run of the mask is fed on its own: a rate or a 0.1 s window never
    pairs samples of two runs (it would span the excluded samples between them).
    """
    t = np.asarray(t, dtype=float)
    tau = np.asarray(tau, dtype=float)
    acc = TorqueIndices(_joints(tau), window_s)
    for run in runs(np.ones(t.size, dtype=bool) if mask is None else mask):
        acc.add(t[run], tau[run])
        acc.restart()
    r = acc.result()
    return {"mat_nm": r.mat_nm, "mart_nm_s": r.mart_nm_s, "mart_0p1s_nm_s": r.mart_0p1s_nm_s}


def method_share(method: np.ndarray, mask: np.ndarray | None = None,
                 names: Mapping[int, str] = METHOD_NAMES) -> dict[str, float]:
    """Fraction of the segment's samples that used each method (codes present only)."""
    method = np.asarray(method, dtype=int)
    sel = np.ones(method.size, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
    if not sel.any():
        return {}
    codes, counts = np.unique(method[sel], return_counts=True)
    total = counts.sum()
    return {names.get(int(c), str(int(c))): float(n / total) for c, n in zip(codes, counts, strict=False)}


def session_segments(t: np.ndarray, e: np.ndarray, tau: np.ndarray, method: np.ndarray,
                     episodes: Iterable[Mapping[str, Any]], tail_s: float = 0.5) -> SegmentReport:
    """Every index over the whole run, the disturbed and the undisturbed segment."""
    eps = [dict(ep) for ep in episodes]
    dist = disturbed_mask(t, eps, tail_s)

    def indices(mask: np.ndarray | None) -> SegmentIndices:
        tr, tq = tracking(e, mask), torque(t, tau, mask)
        return {"mae_rad": tr["mae_rad"], "sae_rad": tr["sae_rad"], "samples": tr["samples"],
                "mat_nm": tq["mat_nm"], "mart_nm_s": tq["mart_nm_s"], "mart_0p1s_nm_s": tq["mart_0p1s_nm_s"],
                "method_share": method_share(method, mask)}

    return {"tail_s": tail_s, "episodes": eps, "whole": indices(None), "disturbed": indices(dist),
            "undisturbed": indices(~dist)}
