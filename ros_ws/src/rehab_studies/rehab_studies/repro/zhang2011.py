"""rehab repro zhang2011: RBF-compensated computed torque on the 2-link leg.

Runs the zhang2011 node set through the real graph in lockstep twice — with
the RBF compensation (eqs. 14-20) and without it (eq. 8) — records each run's
bag under bags/, analyses the bags, and prints measured figures beside the
paper's with a verdict per claim:

- the paper's claim: |e| < 0.005 rad on both joints after t = 9 s with RBF
  (Figs. 5-6);
- a sanity check that is not the paper's (docs/papers.md): without the RBF term
  the error is far larger (an independent numpy model gives ~0.25 rad);
- the share of samples where robot and human torque have the same sign
  (Figs. 7-8 show them alike: assistance mode). The paper gives no number:
  reported, not judged.
"""
from __future__ import annotations

import json
import sys
from datetime import datetime
from pathlib import Path
from typing import TypedDict

import numpy as np

from rehab_contracts import topics

STUDY = "zhang2011"
PAPER_BOUND_RAD = 0.005
AFTER_S = 9.0
CASES = {"rbf": "computed_torque_rbf", "no_rbf": "computed_torque"}


class BagEvaluation(TypedDict):
    """One recorded run: the errors per joint and the torques' same-sign share."""

    bag: str
    joints: list[str]
    mae_after_9s_rad: dict[str, float | None]
    mae_rad: dict[str, float]
    same_sign_share: dict[str, float]
    samples: int
    faults: int


class Zhang2011Report(TypedDict):
    study: str
    duration_s: float
    rbf: BagEvaluation
    no_rbf: BagEvaluation
    claims: dict[str, bool]
    paper: dict[str, float]


def add_arguments(parser) -> None:
    parser.add_argument("--duration", type=float, default=15.0, help="simulated seconds per run (paper: 15)")


def _joint_topic(bag: Path, topic: str) -> tuple[np.ndarray, list[str], np.ndarray]:
    """(stamps ns, names, effort) of a sensor_msgs/JointState topic."""
    from rehab_bag.reader import BagStream

    stamps, efforts, names = [], [], []
    with BagStream(bag) as r:
        for _, _, m in r.decoded([topic]):
            stamps.append(m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec)
            names = list(m.name)
            efforts.append(np.asarray(m.effort, dtype=float))
    return np.asarray(stamps, dtype=np.int64), names, np.asarray(efforts)


def evaluate_bag(bag: Path) -> BagEvaluation:
    from rehab_analysis.indices import TrackingIndices
    from rehab_bag.reader import load_session

    s = load_session(bag)
    ref = {int(ns): i for i, ns in enumerate(s.ref_ns)}
    cmd = {int(ns): i for i, ns in enumerate(s.cmd_ns)}
    rows = [(i, ref[int(ns)], cmd[int(ns)]) for i, ns in enumerate(s.state_ns) if int(ns) in ref and int(ns) in cmd]
    si, ri_, ci = (np.array(x) for x in zip(*rows, strict=False))
    t = s.state_t[si] - s.state_t[si][0]
    e = s.q[si] - s.qd[ri_]
    tau_robot = s.tau[ci]
    p_ns, p_names, p_eff = _joint_topic(bag, topics.PATIENT_EFFORT)
    pidx = {int(ns): i for i, ns in enumerate(p_ns)}
    order = [p_names.index(j) for j in s.joint_names]
    human = np.array([p_eff[pidx[int(ns)]][order] for ns in s.state_ns[si]])
    tracking = TrackingIndices(len(s.joint_names), AFTER_S)
    tracking.add(e, t)
    tr = tracking.result()
    active = (np.abs(human) > 1e-9) & (np.abs(tau_robot) > 1e-9)
    same = (np.sign(human) == np.sign(tau_robot)) & active
    return {
        "bag": str(bag),
        "joints": s.joint_names,
        "mae_after_9s_rad": dict(zip(s.joint_names, tr.mae_after_rad, strict=True)),
        "mae_rad": dict(zip(s.joint_names, tr.mae_rad, strict=True)),
        "same_sign_share": {j: float(same[:, i].sum() / max(1, active[:, i].sum()))
                            for i, j in enumerate(s.joint_names)},
        "samples": int(t.size),
        "faults": sum(1 for d in s.diagnostics if d[1] == 2),
    }


def run(args) -> int:
    from rehab_tools.nodeset import NodeSetError, load_nodeset
    from rehab_tools.runner import run_nodeset

    root = Path.cwd()
    base = root / "bags" / f"repro_zhang2011_{datetime.now():%Y%m%d_%H%M%S}"
    log = (lambda m: print(m, file=sys.stderr)) if args.json else print
    results: dict[str, BagEvaluation] = {}
    for case, law in CASES.items():
        try:
            res = run_nodeset(load_nodeset("zhang2011"), duration_s=args.duration, bag=base / case,
                              overrides=[f"law={law}", *args.set], log=log)
        except NodeSetError as exc:
            print(f"rehab repro zhang2011: {exc}", file=sys.stderr)
            return 2
        if not res.ok:
            print(f"rehab repro zhang2011: the {case} run failed: {'; '.join(res.problems)}", file=sys.stderr)
            return 1
        results[case] = evaluate_bag(base / case)
    rbf, no = results["rbf"], results["no_rbf"]
    claims = {
        "rbf_error_below_0.005_rad_after_9s": all(v is not None and v < PAPER_BOUND_RAD
                                                  for v in rbf["mae_after_9s_rad"].values()),
        "no_rbf_error_far_larger (sanity, not the paper's)": all(
            no["mae_after_9s_rad"][j] > 10 * rbf["mae_after_9s_rad"][j] for j in rbf["joints"]),
    }
    report: Zhang2011Report = {"study": STUDY, "duration_s": args.duration, "rbf": rbf, "no_rbf": no, "claims": claims,
              "paper": {"mae_after_9s_rad_bound": PAPER_BOUND_RAD, "no_rbf_independent_check_rad": 0.25}}
    if args.json:
        print(json.dumps(report))
    else:
        print(format_report(report))
    return 0  # ran; a claim that is not reproduced is reported, not an error


def format_report(r: Zhang2011Report) -> str:
    lines = [f"zhang2011 — computed torque with and without RBF compensation, {r['duration_s']:g} s, "
             "through the graph (lockstep, recorded)", ""]
    lines.append(f"{'joint':<14} {'paper':>14} {'RBF max|e| t>=9s':>18} {'no RBF t>=9s':>14} "
                 f"{'RBF max|e|':>11} {'same-sign share':>16}")
    for j in r["rbf"]["joints"]:
        lines.append(f"{j:<14} {'< 0.005 rad':>14} {r['rbf']['mae_after_9s_rad'][j]:>18.5f} "
                     f"{r['no_rbf']['mae_after_9s_rad'][j]:>14.5f} {r['rbf']['mae_rad'][j]:>11.5f} "
                     f"{r['rbf']['same_sign_share'][j]:>16.3f}")
    lines.append("")
    for name, ok in r["claims"].items():
        lines.append(f"  {'PASS' if ok else 'FAIL'}  {name}")
    lines.append("  (same-sign share of robot and human torque: the paper's Figs. 7-8 show them alike, no number)")
    lines.append(f"  bags: {Path(r['rbf']['bag']).parent}")
    return "\n".join(lines)
