"""What the tables need from one in-process session (plain numpy)."""
from __future__ import annotations

from typing import Any, TypedDict

import numpy as np


class Torque(TypedDict):
    mat: float
    mart: float
    mart01: float


class SessionSummary(TypedDict):
    """One session's figures: per segment (``disturbed``, ``undisturbed``) the
    tracking (``mae``, ``sae``, ``sae_100hz``, ``mae_path``, ``sae_path``, ...),
    ``samples`` and ``methods`` (code -> samples); the whole run's torque."""

    disturbed: dict[str, Any]
    undisturbed: dict[str, Any]
    torque: Torque

#: rates SAE is also summed at, besides the control rate (pan2013 gives no recording rate)
SAE_RATES_HZ = (100.0,)


def session_summary(t: np.ndarray, e: np.ndarray, tau: np.ndarray, method: np.ndarray,
                    episodes: list[dict[str, Any]], tail_s: float, e_path: np.ndarray | None = None) -> SessionSummary:
    """What the tables need from one session (joint 0): disturbed and undisturbed
    tracking (MAE, SAE and sample counts), whole-run torque indices, method counts.

    Each segment also has SAE summed at every rate of :data:`SAE_RATES_HZ`
    (``sae_100hz``: every 10th sample), and, with ``e_path`` (the error against
    the method's path without eq. 3's pulse), ``mae_path``/``sae_path``/
    ``sae_path_100hz``."""
    from rehab_analysis import segments as sg

    e0, tau0 = np.asarray(e)[:, 0], np.asarray(tau)[:, 0]
    p0 = e0 if e_path is None else np.asarray(e_path)[:, 0]
    dt = float(t[1] - t[0]) if len(t) > 1 else 1e-3
    dist = sg.disturbed_mask(t, episodes, tail_s)
    out: dict[str, Any] = {}
    for name, mask in (("disturbed", dist), ("undisturbed", ~dist)):
        tr = sg.tracking(e0, mask)
        codes, counts = np.unique(np.asarray(method)[mask], return_counts=True)
        seg = {"mae": tr["mae_rad"][0], "sae": tr["sae_rad"][0], "samples": tr["samples"],
               "methods": {int(c): int(n) for c, n in zip(codes, counts, strict=False)}}
        for variant, ev in (("", e0), ("_path", p0)):
            if variant:
                tv = sg.tracking(ev, mask)
                seg["mae" + variant], seg["sae" + variant] = tv["mae_rad"][0], tv["sae_rad"][0]
            for rate in SAE_RATES_HZ:
                stride = max(1, int(round(1.0 / (rate * dt))))
                seg[f"sae{variant}_{rate:g}hz"] = sg.tracking(ev[::stride], mask[::stride])["sae_rad"][0]
        out[name] = seg
    tq = sg.torque(t, tau0)
    torque: Torque = {"mat": tq["mat_nm"][0], "mart": tq["mart_nm_s"][0], "mart01": tq["mart_0p1s_nm_s"][0]}
    return {"disturbed": out["disturbed"], "undisturbed": out["undisturbed"], "torque": torque}

