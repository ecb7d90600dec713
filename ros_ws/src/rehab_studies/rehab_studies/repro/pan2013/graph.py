"""The graph runs of pan2013: one recorded lockstep session, its agreement
with the in-process run of the same case, and Fig. 8 from them."""
from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from rehab_studies.repro.pan2013.config import NODESET


def run_graph_case(method: str, session: str, overrides: list[str], bag: Path, domain: int, log) -> dict[str, Any]:
    from rehab_analysis.segment_report import session_arrays
    from rehab_tools.nodeset import load_nodeset
    from rehab_tools.runner import run_nodeset

    t0 = time.monotonic()
    res = run_nodeset(load_nodeset(NODESET), duration_s=None, bag=bag, overrides=overrides, log=lambda m: None,
                      domain_id=domain, wall_timeout_s=900)
    log(f"[repro pan2013] graph {method}/{session}: {'ok' if res.ok else 'FAILED'} in "
        f"{time.monotonic() - t0:.0f} s -> {bag}")
    if not res.ok:
        return {"ok": False, "problems": res.problems, "bag": str(bag)}
    return {"ok": True, "bag": str(bag), "arrays": session_arrays(bag)}



def agreement(graph: dict[str, Any], inproc: dict[str, Any]) -> dict[str, Any]:
    g, p = graph["arrays"], inproc["arrays"]
    n = min(g["q"].shape[0], p["q"].shape[0])
    same_length = g["q"].shape[0] == p["q"].shape[0]
    dq = float(np.max(np.abs(g["q"][:n] - p["q"][:n])))
    dqd = float(np.max(np.abs(g["qd"][:n] - p["qd"][:n])))
    dtau = float(np.max(np.abs(g["tau"][:n] - p["tau"][:n])))
    methods = bool(np.array_equal(g["method"][:n], p["method"][:n]))
    return {"samples": int(g["q"].shape[0]), "max_abs_q_rad": dq, "max_abs_qd_rad": dqd, "max_abs_tau_nm": dtau,
            "methods_equal": methods,
            "agree": bool(same_length and methods and max(dq, dqd) <= 1e-9 and dtau <= 1e-6)}


def plot_fig8(runs: dict[str, dict[str, Any]], episodes: dict[str, list], tail_s: float, path: Path,
              source: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rehab_analysis.segments import disturbed_mask

    fig, axes = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True)
    for ax, session in zip(axes, ("small", "large"), strict=False):
        a = runs[session]
        t, m = np.asarray(a["t"]), np.asarray(a["method"])
        mask = disturbed_mask(t, episodes[session], tail_s)
        ax.fill_between(t, -0.3, 2.3, where=mask, color="0.85", step="mid", label="disturbed segment")
        ax.step(t, m, where="post", color="C0", lw=1.2, label="method in use")
        rho = a.get("rho")
        if rho is not None and len(rho[0]):
            ax2 = ax.twinx()
            ax2.plot(rho[0], rho[1], color="C3", lw=0.6, alpha=0.7)
            ax2.set_ylim(0, 1)
            ax2.set_ylabel("ρ_max", color="C3")
        ax.set_yticks([0, 1, 2])
        ax.set_yticklabels(["0 LSPB", "1 linear", "2 pulse linear"])
        ax.set_ylim(-0.3, 2.3)
        ax.set_title(f"({'a' if session == 'small' else 'b'}) {session} disturbance", loc="left", fontsize=10)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"pan2013 Fig. 8 reproduced: dynamic interpolation method over time ({source})", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)

