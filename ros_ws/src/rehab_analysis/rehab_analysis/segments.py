"""pan2013's indices per segment of a session: disturbed and undisturbed.

A session's disturbed segment is the union of its disturbance episodes
[start, start + duration), each extended by ``tail_s`` of recovery (the
tracking error of an underdamped arm rings on after the disturbance stops);
the rest is undisturbed (pan2013 Table 2's "exclusive disturbance
segments"). Over the whole run and over each segment, per joint:

- MAE max |e| and SAE Σ|e| over the segment's samples (1 kHz), e = q − q_ref;
- MAT max |τ|, MART max |Δτ/Δt| over consecutive samples both in the
  segment, 0.1 s MART max |τ(t+0.1) − τ(t)|/0.1 over pairs both in it;

and how often each interpolation method (rehab_msgs/Reference METHOD_*) was
in use. Plain numpy on arrays: :mod:`rehab_analysis.segment_report` reads them
from a bag, the reproduction from in-process runs.
"""
from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from rehab_contracts.codes import METHOD_NAMES

_TOL = 1e-9


def disturbed_mask(t: np.ndarray, episodes: Iterable[Mapping[str, Any]], tail_s: float = 0.5) -> np.ndarray:
    """True where a sample lies in an episode or in the ``tail_s`` after it."""
    t = np.asarray(t, dtype=float)
    mask = np.zeros(t.shape, dtype=bool)
    for ep in episodes:
        start = float(ep["start_s"])
        end = start + float(ep["duration_s"]) + float(tail_s)
        mask |= (t >= start - _TOL) & (t < end - _TOL)
    return mask


def _2d(x: np.ndarray) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    return x[:, None] if x.ndim == 1 else x


def tracking(e: np.ndarray, mask: np.ndarray | None = None) -> dict[str, Any]:
    """MAE and SAE per joint over the samples of ``mask`` (all when None)."""
    e = _2d(e)
    sel = np.ones(e.shape[0], dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
    if not sel.any():
        return {"mae_rad": [None] * e.shape[1], "sae_rad": [0.0] * e.shape[1], "samples": 0}
    a = np.abs(e[sel])
    return {"mae_rad": a.max(axis=0).tolist(), "sae_rad": a.sum(axis=0).tolist(), "samples": int(sel.sum())}


def torque(t: np.ndarray, tau: np.ndarray, mask: np.ndarray | None = None, window_s: float = 0.1) -> dict[str, Any]:
    """MAT, MART and windowed MART per joint, within ``mask`` (all when None)."""
    t = np.asarray(t, dtype=float)
    tau = _2d(tau)
    sel = np.ones(t.size, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
    none = [None] * tau.shape[1]
    out: dict[str, Any] = {"mat_nm": none, "mart_nm_s": none, "mart_0p1s_nm_s": none}
    if not sel.any():
        return out
    out["mat_nm"] = np.abs(tau[sel]).max(axis=0).tolist()
    pair = sel[:-1] & sel[1:]
    if pair.any():
        rate = np.abs(np.diff(tau, axis=0)) / np.diff(t)[:, None]
        out["mart_nm_s"] = rate[pair].max(axis=0).tolist()
    later = np.searchsorted(t, t + window_s - _TOL, side="left")
    ok = (later < t.size) & sel
    ok[ok] &= sel[later[ok]]
    if ok.any():
        idx = np.flatnonzero(ok)
        out["mart_0p1s_nm_s"] = (np.abs(tau[later[idx]] - tau[idx]).max(axis=0) / window_s).tolist()
    return out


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
                     episodes: Iterable[Mapping[str, Any]], tail_s: float = 0.5) -> dict[str, Any]:
    """Every index over the whole run, the disturbed and the undisturbed segment."""
    episodes = list(episodes)
    dist = disturbed_mask(t, episodes, tail_s)
    out: dict[str, Any] = {"tail_s": tail_s, "episodes": episodes}
    for name, mask in (("whole", None), ("disturbed", dist), ("undisturbed", ~dist)):
        out[name] = {**tracking(e, mask), **torque(t, tau, mask), "method_share": method_share(method, mask)}
    return out
