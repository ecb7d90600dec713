"""rehab repro pehlivan2013: Slotine-Li adaptive control vs PD on the wrist.

The pehlivan2013 node set (wrist flexion/extension, 0.95 Hz, 0.3 rad, 9 s,
1 kg relaxed-hand load) runs through the real graph in lockstep for each
controller — adaptive, PD with the same feedback gains (Kp = K_D Λ,
Kd = K_D), PD with three times those gains — at the nominal load and, without
re-tuning, at 0.5 and 2 kg; every run is recorded and analysed from its bag.

The paper tuned its gains so the adaptive controller stays within 0.6°; that
is a tuning target, not a result. Ours were tuned the same way once, on the
nominal case (the node set's defaults; README). The errors are taken after
the first 2 s (two cycles of adaptation from zero parameters), the window
where the paper's Fig. 4 shows the adaptive error settled; whole-run figures
are in the JSON too. Claims (docs/papers.md): adaptive better than PD with the
same gains; PD at 3x within a factor 1.5 of the adaptive error.
"""
from __future__ import annotations

import json
import sys
from datetime import datetime
from pathlib import Path
from typing import Any, TypedDict

import numpy as np

STUDY = "pehlivan2013"
SETTLE_S = 2.0
LOADS_KG = (1.0, 0.5, 2.0)
FACTOR = 1.5


class Errors(TypedDict, total=False):
    """One run's tracking error after SETTLE_S (``bag`` when recorded)."""

    mae_deg: float
    rms_deg: float
    mae_whole_run_deg: float
    samples: int
    bag: str


class WristRun(TypedDict):
    """One in-process run of a map cell."""

    case: str
    seed: int
    mae_deg: float
    rms_deg: float


class Pehlivan2013Report(TypedDict):
    study: str
    gains: dict[str, float]
    settle_s: float
    tuning_target_deg: float
    tuning_target_met: bool
    adaptive: Errors
    pd_same_gains: Errors
    pd_3x_gains: Errors
    loads: dict[str, dict[str, Errors]]
    claims: dict[str, bool]
    maps: dict[str, Any]


def add_arguments(parser) -> None:
    parser.add_argument("--duration", type=float, default=9.0, help="simulated seconds per run (paper: 9)")
    parser.add_argument("--loads", type=float, nargs="+", default=list(LOADS_KG),
                        help="hand loads [kg]; the first is the nominal (tuning) case")


def cases(lam: float, kd: float) -> dict[str, list[str]]:
    return {
        "adaptive": ["law=slotine_li_rbf"],
        "pd_same_gains": ["law=pd", f"kp=[{kd * lam}]", f"kv=[{kd}]"],
        "pd_3x_gains": ["law=pd", f"kp=[{3 * kd * lam}]", f"kv=[{3 * kd}]"],
    }


def errors_deg(bag: Path) -> Errors:
    from rehab_bag.reader import load_session

    s = load_session(bag)
    ref = {int(ns): i for i, ns in enumerate(s.ref_ns)}
    rows = [(i, ref[int(ns)]) for i, ns in enumerate(s.state_ns) if int(ns) in ref]
    si, ri_ = (np.array(x) for x in zip(*rows, strict=False))
    t = s.state_t[si] - s.state_t[si][0]
    e = np.degrees(np.abs(s.q[si, 0] - s.qd[ri_, 0]))
    w = t >= SETTLE_S
    return {"mae_deg": float(e[w].max()), "rms_deg": float(np.sqrt(np.mean(e[w] ** 2))),
            "mae_whole_run_deg": float(e.max()), "samples": int(t.size)}


def run(args) -> int:
    from rehab_studies.map_table import map_verdicts, shipped_maps
    from rehab_tools.inprocess import node_parameters
    from rehab_tools.nodeset import NodeSetError, load_nodeset
    from rehab_tools.runner import run_nodeset

    base = Path.cwd() / "bags" / f"repro_pehlivan2013_{datetime.now():%Y%m%d_%H%M%S}"
    log = (lambda m: print(m, file=sys.stderr)) if args.json else print
    cp = node_parameters(load_nodeset("pehlivan2013"), "rehab_control", "controller")
    lam, kd = float(cp["sl_lambda"][0]), float(cp["sl_kd"][0])
    results: dict[str, dict[str, Errors]] = {}
    for load in args.loads:
        key = f"{load:g}kg"
        results[key] = {}
        for name, overrides in cases(lam, kd).items():
            bag = base / f"{key}_{name}"
            try:
                res = run_nodeset(load_nodeset("pehlivan2013"), duration_s=args.duration, bag=bag,
                                  overrides=[*overrides, f"plant.payload_kg={load}", *args.set], log=log)
            except NodeSetError as exc:
                print(f"rehab repro pehlivan2013: {exc}", file=sys.stderr)
                return 2
            if not res.ok:
                print(f"rehab repro pehlivan2013: run {key}/{name} failed: {'; '.join(res.problems)}",
                      file=sys.stderr)
                return 1
            results[key][name] = {**errors_deg(bag), "bag": str(bag)}
    claims: dict[str, bool] = {}
    for key, r in results.items():
        a, p1, p3 = r["adaptive"]["mae_deg"], r["pd_same_gains"]["mae_deg"], r["pd_3x_gains"]["mae_deg"]
        claims[f"{key}: adaptive better than PD with the same gains"] = a < p1
        claims[f"{key}: PD at 3x gains within {FACTOR:g}x of adaptive"] = max(a, p3) / min(a, p3) <= FACTOR
    nominal = results[f"{args.loads[0]:g}kg"]
    report: Pehlivan2013Report = {"study": STUDY, "gains": {"lambda": lam, "kd": kd, "pd_kp": kd * lam, "pd_kd": kd},
              "settle_s": SETTLE_S, "tuning_target_deg": 0.6,
              "tuning_target_met": nominal["adaptive"]["mae_deg"] <= 0.6,
              "adaptive": nominal["adaptive"], "pd_same_gains": nominal["pd_same_gains"],
              "pd_3x_gains": nominal["pd_3x_gains"], "loads": results, "claims": claims,
              "maps": map_verdicts(shipped_maps(STUDY))}
    if args.json:
        print(json.dumps(report))
    else:
        print(format_report(report))
    return 0


def format_report(r: Pehlivan2013Report) -> str:
    from rehab_studies.map_table import format_map_verdicts

    g = r["gains"]
    lines = [f"pehlivan2013 — wrist 0.95 Hz 0.3 rad sinusoid, errors after {r['settle_s']:g} s, through the graph",
             f"gains (tuned once on the nominal 1 kg case for 0.6 deg): Lambda {g['lambda']:g}, K_D {g['kd']:g}; "
             f"PD same gains Kp {g['pd_kp']:g}, Kd {g['pd_kd']:g}", "",
             f"{'load':<7} {'controller':<15} {'max |e| deg':>12} {'rms deg':>9} {'whole run max':>14}"]
    for key, rr in r["loads"].items():
        for name, v in rr.items():
            lines.append(f"{key:<7} {name:<15} {v['mae_deg']:>12.3f} {v['rms_deg']:>9.3f} "
                         f"{v['mae_whole_run_deg']:>14.3f}")
    lines.append(f"  paper: adaptive within 0.6 deg (tuning target: "
                 f"{'met' if r['tuning_target_met'] else 'NOT met'} here)")
    for name, ok in r["claims"].items():
        lines.append(f"  {'PASS' if ok else 'FAIL'}  {name}")
    if r.get("maps"):
        lines += ["", "Across the shipped claim maps (docs/maps; in-process, rehab repro pehlivan2013 --map):"]
        lines += format_map_verdicts(r["maps"], r["maps"])
    return "\n".join(lines)


# ---------------------------------------------------------------------------- claim map (``--map``)
#: off the trajectory: the wrist starts this far from the sine's first point [rad] (half its amplitude)
OFF_START_RAD = 0.15
#: the pehlivan2013 plant has no random part unless the map adds a tremor: one run per case by default
MAP_SEEDS = 1
#: with a tremor (random frequency, phase and size per seed), a tie is rerun with this many seeds
MAP_TIE_SEEDS = 5
#: the tremor axis: a burst on the wrist over the judged window (after SETTLE_S), 5-7 Hz (the plant's)
TREMOR_START_S = SETTLE_S
MAP_NODE_PARAMS = True
MAP_AXES = {
    "adaptation_speed": "factor on every adaptation gain (sl_gamma_a, sl_gamma_v, sl_gamma_rbf; 1 = the node set's)",
    "start": f"on (the wrist starts on the trajectory) | off ({OFF_START_RAD:g} rad away)",
    "rbf_count": "Gaussian RBFs per DOF (sl_rbf_count; paper: 80)",
    "load_kg": "the hand load (plant payload_kg; paper: 1)",
    "tremor_nm": "a seeded tremor burst on the wrist over the judged window [N m] (paper: a relaxed hand, 0)",
}
MAP_DEFAULTS = {"adaptation_speed": 1.0, "start": "on", "rbf_count": 80, "load_kg": 1.0, "tremor_nm": 0.0}


def map_base(args) -> dict[str, Any]:
    return dict(MAP_DEFAULTS)


def _map_overrides(cell: dict[str, Any], case: str) -> list[str]:
    from rehab_tools.inprocess import node_parameters
    from rehab_tools.nodeset import load_nodeset

    cp = node_parameters(load_nodeset(STUDY), "rehab_control", "controller")
    lam, kd = float(cp["sl_lambda"][0]), float(cp["sl_kd"][0])
    if cell["start"] not in ("on", "off"):
        raise ValueError(f"start must be on or off, not {cell['start']!r}")
    out = [*cases(lam, kd)[case], f"plant.payload_kg={float(cell['load_kg'])}",
           f"controller.sl_rbf_count={int(cell['rbf_count'])}"]
    f = float(cell["adaptation_speed"])
    out += [f"controller.{g}={float(cp[g]) * f:.9g}" for g in ("sl_gamma_a", "sl_gamma_v", "sl_gamma_rbf")]
    if cell["start"] == "off":
        out.append(f"plant.initial_positions=[{OFF_START_RAD}]")
    tremor = float(cell.get("tremor_nm", 0.0))
    if not tremor >= 0:
        raise ValueError(f"tremor_nm must be >= 0, not {tremor}")
    if tremor > 0:
        out.append(f"plant.disturbances=tremor {TREMOR_START_S:g} {load_duration_s() - TREMOR_START_S:g} {tremor:g}")
    out += [f"{k}={v}" for k, v in cell.items() if k not in MAP_DEFAULTS]   # NODE.NAME axes
    return out


def load_duration_s() -> float:
    from rehab_tools.nodeset import load_nodeset

    return float(load_nodeset(STUDY).duration_s)


def map_jobs(cell: dict[str, Any], seeds: list[int], extra: list[str]) -> list[tuple]:
    return [(case, tuple([*_map_overrides(cell, case), f"plant.seed={s}", *extra]), s)
            for case in ("adaptive", "pd_same_gains", "pd_3x_gains") for s in seeds]


def map_run_job(job: tuple) -> WristRun:
    """One in-process run: max |e| after SETTLE_S [deg] (as the graph study reads its bags)."""
    from rehab_tools.inprocess import run_inprocess
    from rehab_tools.nodeset import load_nodeset

    case, overrides, seed = job
    run = run_inprocess(load_nodeset(STUDY), None, list(overrides))
    e = np.degrees(np.abs(run.q[:, 0] - run.qd[:, 0]))
    w = run.t >= SETTLE_S
    return {"case": case, "seed": seed, "mae_deg": float(e[w].max()), "rms_deg": float(np.sqrt(np.mean(e[w] ** 2)))}


def map_claims(cell: dict[str, Any], results: dict[tuple, dict[str, Any]], seeds: list[int]) -> dict[str, Any]:
    """Per seed the margin of each claim; over seeds the verdict (:func:`seeded_verdict`)."""
    from rehab_studies.verdicts import seeded_verdict

    by: dict[tuple[str, int], float] = {(r["case"], r["seed"]): r["mae_deg"] for r in results.values()}
    better, within = [], []
    for s in seeds:
        a, p1, p3 = (by[(c, s)] for c in ("adaptive", "pd_same_gains", "pd_3x_gains"))
        better.append((p1 - a) / p1)
        within.append(FACTOR / (max(a, p3) / min(a, p3)) - 1.0)
    a, p1, p3 = (float(np.mean([by[(c, s)] for s in seeds])) for c in ("adaptive", "pd_same_gains", "pd_3x_gains"))
    return {
        "adaptive better than PD with the same gains": seeded_verdict(
            better, f"adaptive {a:.3f} vs PD {p1:.3f} deg"),
        f"PD at 3x gains within {FACTOR:g}x of adaptive": seeded_verdict(
            within, f"adaptive {a:.3f} vs PD 3x {p3:.3f} deg (ratio {max(a, p3) / min(a, p3):.2f})"),
    }
