"""rehab repro pan2013: dynamic interpolation driven by the limb's physical state.

The pan2013 node set (Barrett WAM joint 3, horizontal shoulder
flexion/extension between −0.45 and 0.45 rad, 18.1 s, PID of eq. 5 with the
paper's gains fed by position-based impedance, eq. 4) is run for each of
linear, pulse linear, LSPB and dynamic interpolation, as the paper ran it:
per method a session with small disturbances and one with large ones; the
undisturbed parts of both make Table 2's "exclusive disturbance segments"
columns. Every case runs for N seeds (default 5: seeds 1..N) in the
in-process runner (on Dask: :mod:`rehab_studies.batch`) and is averaged; the first seed of every method and session
also runs through the real graph in lockstep, is recorded under bags/, and
is checked to agree with its in-process run (``--graph-methods`` narrows the
graph runs to some methods: they take most of the study's time). The impedance, the χ scales
and the ρ thresholds were fixed once on calibration seed 1000, never among
the reported seeds (``--calibrate`` repeats that calibration and prints the
values; the node set holds the ones used).

What the paper leaves open (the session's sweeps, SAE's rate, eq. 3's reading,
the arm's damping, the disturbances) is a reading (``--reading NAME``,
``--with PARAM=VALUE``; :mod:`rehab_studies.repro.pan2013.readings`); the default
is the one the evidence favours. ``--map PARAM=LIST ...`` maps the claims
over up to three of them (:mod:`rehab_studies.claim_map`). The calibration
is the node set's whatever the reading (it was made once, under the control
reading).

Prints Tables 2 and 3 measured beside the paper's, the claims of docs/papers.md
(a difference smaller than the seeds' spread — the larger of the two
standard deviations over seeds — is a tie), the method share per segment,
and writes the method-over-time plot of the paper's Fig. 8 as a PNG.
"""
from __future__ import annotations

import json
import os
import sys
import threading
import time
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np

import rehab_studies.repro.pan2013.readings as rd
from rehab_studies.repro.pan2013.claims import aggregate, claim_verdicts, evaluate_claims
from rehab_studies.repro.pan2013.config import (
    DEFAULT_SEEDS,
    NODESET,
    PAPER_TABLE2,
    PAPER_TABLE3,
    STUDY,
    case_overrides,
    experiment,
)
from rehab_studies.repro.pan2013.maps import per_seed_of
from rehab_studies.repro.pan2013.report import format_report, implied_rates

#: a session's results by (method, session, seed)
Results = dict[tuple[str, str, int], dict[str, Any]]


class RequestError(ValueError):
    """A request the study refuses before anything runs (exit code 2)."""


def add_arguments(parser) -> None:
    parser.add_argument("--no-graph", action="store_true", help="skip the graph runs (in-process only)")
    parser.add_argument("--graph-jobs", type=int, default=2, help="graph runs in parallel (default 2)")
    parser.add_argument("--graph-methods", default=None, metavar="M1,M2",
                        help="run only these methods' sessions through the graph (default: every method; "
                             "'dynamic' keeps Fig. 8 from the graph in about a quarter of the time)")
    parser.add_argument("--out", default=None, help="directory for the graph bags and the Fig. 8 PNG "
                        "(default bags/repro_pan2013_<date>)")
    parser.add_argument("--reading", default=rd.DEFAULT, choices=list(rd.NAMED),
                        help=f"the reading of the paper's open points to run (default {rd.DEFAULT}, the one the "
                             "evidence favours; 'control' is the reproduction before the readings; docs/pan2013.md)")
    parser.add_argument("--with", dest="with_", action="append", default=[], metavar="PARAM=VALUE",
                        help=f"a reading parameter on top of --reading ({', '.join(rd.PARAMS)}); repeatable")
    parser.add_argument("--calibrate", action="store_true",
                        help="repeat the one-off calibration on the calibration seed and print its values")


def _request(args, cfg: dict[str, Any]) -> tuple[dict[str, Any], list[int], list[str]]:
    """The reading, the seeds and the graph's methods; every override checked before anything runs."""
    from rehab_tools.nodeset import NodeSetError, load_nodeset

    reading = rd.reading(args.reading, args.with_)
    n_seeds = args.seeds if args.seeds is not None else DEFAULT_SEEDS
    if n_seeds < 1:
        raise RequestError("--seeds must be >= 1")
    seeds = list(range(1, n_seeds + 1))
    if cfg["calibration_seed"] in seeds:
        raise RequestError(f"the calibration seed {cfg['calibration_seed']} must not be reported; use fewer seeds")
    try:
        for method in cfg["methods"]:
            for session in cfg["sessions"].values():
                load_nodeset(NODESET).apply_overrides([*case_overrides(method, session, seeds[0], list(args.set)),
                                                       *rd.run_overrides(reading, method)])
    except NodeSetError as exc:
        raise RequestError(str(exc)) from exc
    if reading["pulse_sign_vs"] != "linear" and not args.no_graph:
        raise RequestError("pulse_sign_vs=impedance is in-process only (the graph's interpolator does not see the "
                           "impedance's yield): add --no-graph")
    graph_methods = cfg["methods"] if not getattr(args, "graph_methods", None) else \
        [m.strip() for m in args.graph_methods.split(",") if m.strip()]
    unknown = [m for m in graph_methods if m not in cfg["methods"]]
    if unknown:
        raise RequestError(f"--graph-methods {unknown} not among the methods {cfg['methods']}")
    return reading, seeds, graph_methods


def run_inprocess_cases(cfg: dict[str, Any], reading: dict[str, Any], seeds: list[int], extra: list[str],
                        batches) -> Results:
    """Every method x session x seed in-process, one batch (the first seed keeps its arrays)."""
    from rehab_studies.repro.pan2013.runs import run_job

    jobs = [(m, s, tuple(cfg["sessions"][s]), seed, tuple(extra), cfg["tail_s"], rd.run_key(reading, m),
             seed == seeds[0]) for m in cfg["methods"] for s in cfg["sessions"] for seed in seeds]
    batches.log(f"[repro pan2013] {len(jobs)} in-process sessions ({len(cfg['methods'])} methods x "
                f"{len(cfg['sessions'])} sessions x {len(seeds)} seeds)")
    out = batches.map(run_job, jobs, "pan2013 in-process",
                      on_result=lambda i, r: {"method": r["method"], "session": r["session"], "seed": r["seed"]})
    return {(r["method"], r["session"], r["seed"]): r for r in out}


def run_graph_cases(cfg: dict[str, Any], reading: dict[str, Any], methods: list[str], seed: int, extra: list[str],
                    out_dir: Path, parallel: int, log) -> dict[tuple[str, str], dict[str, Any]]:
    """The graph runs (real nodes in lockstep, recorded), ``parallel`` at a time
    (each on its own ROS domain; threads: each run is its own processes)."""
    from rehab_studies.progress import Progress
    from rehab_studies.repro.pan2013.graph import run_graph_case

    graph: dict[tuple[str, str], dict[str, Any]] = {}
    lock = threading.Lock()
    queue = list(enumerate((m, s) for m in methods for s in cfg["sessions"]))
    bar = Progress("pan2013 graph", len(queue), "runs")
    bar.start()

    def worker() -> None:
        while True:
            with lock:
                if not queue:
                    return
                i, (m, s) = queue.pop(0)
            over = [*case_overrides(m, cfg["sessions"][s], seed, extra), *rd.run_overrides(reading, m)]
            g = run_graph_case(m, s, over, out_dir / f"{m}_{s}_seed{seed}",
                               domain=1 + (os.getpid() + 13 * i) % 100, log=log)
            with lock:
                graph[(m, s)] = g
                bar.advance()

    threads = [threading.Thread(target=worker) for _ in range(max(1, parallel))]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    bar.close()
    return graph


def graph_checks(graph: dict[tuple[str, str], dict[str, Any]], results: Results, seed: int) -> dict[str, Any]:
    from rehab_studies.repro.pan2013.graph import agreement

    checks: dict[str, Any] = {}
    for (m, s), g in sorted(graph.items()):
        key = f"{m}/{s}"
        checks[key] = agreement(g, results[(m, s, seed)]) if g["ok"] else {"agree": False, "problems": g["problems"]}
        checks[key]["bag"] = g["bag"]
    return checks


def fig8(cfg: dict[str, Any], graph: dict[tuple[str, str], dict[str, Any]], results: Results, seed: int,
         out_dir: Path) -> str | None:
    """Fig. 8 from the recorded dynamic sessions (in-process when the graph did not run)."""
    from rehab_studies.repro.pan2013.graph import plot_fig8

    if "dynamic" not in cfg["methods"]:
        return None
    fig = out_dir / "pan2013_fig8_method.png"
    runs, eps, source = {}, {}, "in-process"
    for s in ("small", "large"):
        g = graph.get(("dynamic", s))
        if g and g["ok"]:
            a = g["arrays"]
            runs[s] = {"t": a["t"], "method": a["method"], "rho": (a["pstil"]["step"] * 1e-3, a["pstil"]["rho_max"])}
            eps[s] = a["episodes"]
            source = f"graph, seed {seed}"
        else:
            a = results[("dynamic", s, seed)]["arrays"]
            runs[s] = {"t": a["t"], "method": a["method"], "rho": (np.arange(a["rho_max"].size) * 1e-3, a["rho_max"])}
            eps[s] = results[("dynamic", s, seed)]["episodes"]
    plot_fig8(runs, eps, cfg["tail_s"], fig, source)
    return str(fig)


def run(args) -> int:
    from rehab_studies.batch import Batches, BatchOptions
    from rehab_studies.map_table import map_verdicts, shipped_maps

    t_start = time.monotonic()
    log = (lambda m: print(m, file=sys.stderr, flush=True)) if args.json else (lambda m: print(m, flush=True))
    extra = list(args.set)
    cfg = experiment()
    try:
        options = BatchOptions.from_args(args)
        if args.calibrate:
            from rehab_studies.repro.pan2013.calibration import calibrate

            with Batches(options) as batches:
                cal = calibrate(extra, log, batches)
            print(json.dumps(cal) if args.json else "\n".join(f"{k}: {v}" for k, v in cal.items()))
            return 0
        reading, seeds, graph_methods = _request(args, cfg)
    except ValueError as exc:
        print(f"rehab repro pan2013: {exc}", file=sys.stderr)
        return 2
    graph_seed = seeds[0]
    out_dir = Path(args.out) if args.out else Path.cwd() / "bags" / f"repro_pan2013_{datetime.now():%Y%m%d_%H%M%S}"
    with Batches(options) as batches:
        results = run_inprocess_cases(cfg, reading, seeds, extra, batches)
        history = [s.as_dict() for s in batches.history]
    t_inproc = time.monotonic() - t_start
    log(f"[repro pan2013] in-process done in {t_inproc:.0f} s")
    graph = {} if args.no_graph else run_graph_cases(cfg, reading, graph_methods, graph_seed, extra, out_dir,
                                                     args.graph_jobs, log)
    t_graph = time.monotonic() - t_start - t_inproc
    per_seed = per_seed_of(reading, results, cfg["methods"], seeds)
    agg = aggregate(per_seed)
    other_rate = 100.0 if float(reading["sae_rate_hz"]) == 1000.0 else 1000.0
    other = aggregate(per_seed_of({**reading, "sae_rate_hz": other_rate}, results, cfg["methods"], seeds))
    verdicts = claim_verdicts(per_seed)
    claims, detail = evaluate_claims(per_seed)
    checks = graph_checks(graph, results, graph_seed)
    figure = fig8(cfg, graph, results, graph_seed, out_dir)
    report: dict[str, Any] = {
        "study": STUDY, "seeds": seeds, "graph_seed": None if args.no_graph else graph_seed,
        "calibration_seed": cfg["calibration_seed"], "methods": cfg["methods"],
        "sessions": cfg["sessions"], "segment_tail_s": cfg["tail_s"], "overrides": extra,
        "table2": agg["table2"], "table3": agg["table3"], "spread": agg["spread"],
        "method_share": agg["method_share"], "claims": claims, "claim_detail": detail,
        "paper": {"table2": {m: {s: {"mae_rad": v[0], "sae_rad": v[1]} for s, v in d.items()}
                             for m, d in PAPER_TABLE2.items()},
                  "table3": {m: {"mat_nm": v[0], "mart_nm_s": v[1], "mart_0p1s_nm_s": v[2]}
                             for m, v in PAPER_TABLE3.items()}},
        "graph_check": checks, "graph_agrees": all(c.get("agree") for c in checks.values()) if checks else None,
        "episodes": {s: results[(cfg["methods"][0], s, graph_seed)]["episodes"] for s in cfg["sessions"]},
        "figure": figure, "out_dir": str(out_dir),
        "runtime_s": {"in_process": t_inproc, "graph": t_graph, "total": time.monotonic() - t_start},
        "batches": history,
        "reading": reading,
        "claim_margins": {k: {"holds": v["holds"], "margin": v["margin"], "band": v["band"], "what": v["what"]}
                          for k, v in verdicts.items()},
        f"table2_sae_{other_rate:g}hz": {m: {seg: d["sae_rad"] for seg, d in t.items()}
                                         for m, t in other["table2"].items()},
        "implied_recording_rate_hz": implied_rates(results, cfg["methods"], seeds),
        "maps": map_verdicts(shipped_maps(STUDY)),
    }
    if args.json:
        print(json.dumps(report))
    else:
        print(format_report(report))
    return 0 if (report["graph_agrees"] is not False) else 1
