"""pan2013's one-off calibration on the calibration seed (docs/pan2013.md)."""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from rehab_studies.repro.pan2013.claims import add_counts
from rehab_studies.repro.pan2013.config import CHI_PERCENTILE, NODESET, YIELD_RAD, case_overrides, experiment
from rehab_studies.repro.pan2013.runs import run_case


def calibrate(extra: list[str], log, batches) -> dict[str, Any]:
    """The one-off calibration on the calibration seed (docs/pan2013.md):

    1. impedance: Md = the arm's inertia about J3 (from the URDF), critical
       damping, and Kd such that the admittance yields at most 1 deg to the
       strongest patient torque of the calibration seed's large session;
    2. χ scales: the 99th percentile of (f_ep + k_p r) and (f_ev + k_v r) over
       the large session's disturbed samples (LSPB runs: the evaluator does not
       act on them) reaches the top of each domain;
    3. ρ thresholds: on a 0.05 grid, the pair whose closed-loop dynamic runs
       (small and large session) best choose LSPB when undisturbed, linear in
       the small and pulse linear in the large disturbed segments (balanced
       accuracy over the three; ties: the middle one).
    """
    from rehab_analysis.segments import disturbed_mask
    from rehab_contracts.robot_model import RobotModel
    from rehab_control.core.pstil.pstil_features import sliding_std
    from rehab_hw_sim.core.robots import resolve_robot_urdf
    from rehab_tools.inprocess import node_parameters, run_inprocess
    from rehab_tools.nodeset import load_nodeset

    cfg = experiment()
    seed = cfg["calibration_seed"]
    ns = load_nodeset(NODESET)
    ns.apply_overrides(list(extra))
    pp = node_parameters(ns, "rehab_hw_sim", "plant")
    ep = node_parameters(ns, "rehab_control", "pstil_evaluator")
    model = RobotModel.from_urdf_string(resolve_robot_urdf(pp["robot"]).read_text())
    md = float(model.mass_matrix(np.zeros(model.nq))[0, 0])

    def run(session, more=()):
        return run_inprocess(load_nodeset(NODESET), None,
                             case_overrides("lspb", cfg["sessions"][session], seed, [*extra, *more]))

    log(f"[calibrate] seed {seed}: 1. impedance from the large session's patient torque")
    large = run("large")
    peak = float(np.max(np.abs(large.patient)))
    kd = peak / YIELD_RAD
    dd = 2.0 * math.sqrt(md * kd)
    imp = [f"controller.impedance_mass=[{md:.6g}]", f"controller.impedance_damping=[{dd:.6g}]",
           f"controller.impedance_stiffness=[{kd:.6g}]"]
    log("[calibrate] 2. chi scales from the LSPB sessions")
    runs = {"small": run("small", imp), "large": run("large", imp)}
    n, kp, kv = int(ep["window"]), float(ep["k_p"]), float(ep["k_v"])
    raw, masks = {}, {}
    for session, r in runs.items():
        e_p, e_v = (r.q - r.qd)[:, 0], (r.v - r.qd_dot)[:, 0]
        w = np.lib.stride_tricks.sliding_window_view(e_p, n)
        rng = np.zeros_like(e_p)
        rng[n:] = (w.max(axis=1) - w.min(axis=1))[:-1]
        raw[session] = (sliding_std(e_p, n) + kp * rng, sliding_std(e_v, n) + kv * rng)
        masks[session] = disturbed_mask(r.t, r.extras["disturbance_episodes"], cfg["tail_s"])
    sel = masks["large"]
    cp = float(np.percentile(raw["large"][0][sel], CHI_PERCENTILE))
    cv = float(np.percentile(raw["large"][1][sel], CHI_PERCENTILE))
    s_p = (float(ep["chi_p_max"]) - float(ep["chi_p_min"])) / cp
    s_v = (float(ep["chi_v_max"]) - float(ep["chi_v_min"])) / cv
    scales = [*imp, f"pstil_evaluator.chi_p_scale={s_p:.6g}", f"pstil_evaluator.chi_v_scale={s_v:.6g}"]
    grid = [round(x, 2) for x in np.arange(0.15, 0.901, 0.05)]
    pairs = [(a, b) for a in grid for b in grid if b > a]
    log(f"[calibrate] 3. rho thresholds: {len(pairs)} pairs x 2 closed-loop dynamic sessions")
    jobs_list = [("dynamic", s, [*cfg["sessions"][s], *scales, f"pstil_evaluator.rho_small={a}",
                                 f"pstil_evaluator.rho_large={b}"], seed, extra, cfg["tail_s"], False)
                 for a, b in pairs for s in ("small", "large")]
    out = batches.map(run_case, jobs_list, "pan2013 calibration")
    scores = {}
    for i, (a, b) in enumerate(pairs):
        small, large = out[2 * i]["summary"], out[2 * i + 1]["summary"]
        und = add_counts(small["undisturbed"]["methods"], large["undisturbed"]["methods"])
        r0 = und.get(0, 0) / max(1, sum(und.values()))
        r1 = small["disturbed"]["methods"].get(1, 0) / max(1, small["disturbed"]["samples"])
        r2 = large["disturbed"]["methods"].get(2, 0) / max(1, large["disturbed"]["samples"])
        scores[(a, b)] = (r0 + r1 + r2) / 3.0
    top = max(scores.values())
    winners = sorted(k for k, v in scores.items() if v >= top - 1e-12)
    best = winners[len(winners) // 2]
    return {"calibration_seed": seed, "impedance_mass": md, "impedance_damping": dd, "impedance_stiffness": kd,
            "peak_patient_torque_nm": peak, "yield_rad": YIELD_RAD, "chi_p_scale": s_p, "chi_v_scale": s_v,
            "raw_p99": {"chi_p": cp, "chi_v": cv}, "rho_small": best[0], "rho_large": best[1],
            "balanced_accuracy": top, "optimal_pairs": len(winners),
            "scores": {f"{a:.2f}/{b:.2f}": round(v, 4) for (a, b), v in sorted(scores.items())}}

