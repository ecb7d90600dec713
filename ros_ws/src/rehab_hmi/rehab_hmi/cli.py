"""rehab: the command line of the rehabilitation robot stack.

    rehab nodesets
    rehab up NODESET [--duration S] [--mode lockstep|realtime] [--bag DIR] [--set NAME=VALUE ...]
    rehab analyze BAG [--json] [--after S]
    rehab params [NODE]
    rehab bench --loop [--json]
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def _root() -> Path:
    import os

    return Path(os.environ.get("REHAB_ROOT", Path.cwd()))


def cmd_nodesets(args: argparse.Namespace) -> int:
    from rehab_hmi.nodeset import list_nodesets, load_nodeset

    sets = list_nodesets()
    if not sets:
        print("no node sets found", file=sys.stderr)
        return 1
    for name in sorted(sets):
        ns = load_nodeset(str(sets[name]))
        nodes = ", ".join(f"{n.name} ({n.package}/{n.executable})" for n in ns.nodes)
        print(f"{name:<14} {ns.description}")
        print(f"{'':<14} nodes: {nodes}; default duration {ns.duration_s or 0:g} s; file {sets[name]}")
    return 0


def cmd_up(args: argparse.Namespace) -> int:
    from rehab_hmi.analysis import AnalysisError, analyze_bag, format_summary
    from rehab_hmi.nodeset import NodeSetError, load_nodeset
    from rehab_hmi.runner import default_bag_path, run_nodeset

    def log(msg: str) -> None:
        print(msg, file=sys.stderr if args.json else sys.stdout, flush=True)

    try:
        ns = load_nodeset(args.nodeset)
        bag = Path(args.bag) if args.bag else default_bag_path(_root(), ns.name)
        result = run_nodeset(ns, duration_s=args.duration, mode=args.mode, bag=bag, overrides=args.set, log=log,
                             wall_timeout_s=args.wall_timeout)
    except NodeSetError as exc:
        print(f"rehab up: {exc}", file=sys.stderr)
        return 2
    log(f"[rehab up] bag: {bag}  ({result.wall_s:.1f} s wall)")
    summary = None
    faults = 0
    try:
        summary = analyze_bag(bag, after_s=args.after)
        faults = summary.get("faults", 0)
    except AnalysisError as exc:
        result.problems.append(f"analysis: {exc}")
    if faults:
        result.problems.append(f"{faults} fault(s) reported on /diagnostics (level ERROR)")
    if args.json:
        print(json.dumps({"bag": str(bag), "ok": result.ok, "problems": result.problems,
                          "analysis": summary}, indent=None))
    else:
        if summary is not None:
            print(format_summary(summary))
        for p in result.problems:
            print(f"[rehab up] problem: {p}")
        print(f"[rehab up] {'OK' if result.ok else 'FAILED'}")
    return 0 if result.ok else 1


def cmd_analyze(args: argparse.Namespace) -> int:
    from rehab_hmi.analysis import AnalysisError, analyze_bag, format_summary

    try:
        result = analyze_bag(Path(args.bag), after_s=args.after)
    except AnalysisError as exc:
        print(f"rehab analyze: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(result))
    else:
        print(format_summary(result))
    return 0


NODE_MODULES = {
    "plant": "rehab_hw_sim.plant_node",
    "controller": "rehab_control.controller_node",
    "interpolator": "rehab_control.interpolator_node",
    "recorder": "rehab_hmi.recorder_node",
}


def cmd_params(args: argparse.Namespace) -> int:
    """Every declared parameter of the nodes, with default, range and meaning."""
    import importlib

    names = [args.node] if args.node else list(NODE_MODULES)
    for name in names:
        if name not in NODE_MODULES:
            print(f"rehab params: unknown node '{name}'; nodes: {', '.join(NODE_MODULES)}", file=sys.stderr)
            return 2
        mod = importlib.import_module(NODE_MODULES[name])
        print(f"{name} ({NODE_MODULES[name]}):")
        for p in mod.PARAMETERS:
            rng = ""
            if p.choices:
                rng = " | ".join(p.choices)
            elif p.min is not None:
                rng = f"[{p.min:g}, {p.max:g}]"
            print(f"  {p.name:<24} {json.dumps(p.default):<26} {rng:<22} {p.description}")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from rehab_hmi.bench.loop import run_loop_bench

    if not args.loop:
        print("rehab bench: choose a benchmark (--loop)", file=sys.stderr)
        return 2
    report = run_loop_bench(steps=args.steps, duration_s=args.duration, json_out=args.json)
    return 0 if report.get("ok", False) else 1


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="rehab", description="Rehabilitation robot stack: node sets, sessions, bags.")
    sub = ap.add_subparsers(dest="command", required=True)

    s = sub.add_parser("nodesets", help="list the node sets")
    s.set_defaults(func=cmd_nodesets)

    s = sub.add_parser("up", help="run a node set, record it, analyse the bag")
    s.add_argument("nodeset", help="node set name (rehab nodesets) or a YAML file")
    s.add_argument("--duration", type=float, default=None, help="simulated seconds (default: the set's)")
    s.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    s.add_argument("--bag", default=None, help="bag directory to create (default bags/<set>_<date-time>)")
    s.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="override a node parameter (NODE.NAME=VALUE for one node); repeatable")
    s.add_argument("--after", type=float, default=9.0, help="mae_after_rad counts errors after S seconds")
    s.add_argument("--wall-timeout", type=float, default=None, help="give up after this many wall seconds")
    s.add_argument("--json", action="store_true", help="one JSON object on stdout")
    s.set_defaults(func=cmd_up)

    s = sub.add_parser("analyze", help="tracking and torque indices of a recorded bag")
    s.add_argument("bag")
    s.add_argument("--json", action="store_true", help="one JSON object on stdout and nothing else")
    s.add_argument("--after", type=float, default=9.0, help="mae_after_rad counts errors after S seconds")
    s.set_defaults(func=cmd_analyze)

    s = sub.add_parser("params", help="the parameters every node declares")
    s.add_argument("node", nargs="?", default=None)
    s.set_defaults(func=cmd_params)

    s = sub.add_parser("bench", help="benchmarks that print figures")
    s.add_argument("--loop", action="store_true", help="transport round trip and lockstep steps per second")
    s.add_argument("--steps", type=int, default=3000, help="round trips for the transport figure")
    s.add_argument("--duration", type=float, default=10.0, help="simulated seconds of the lockstep run")
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=cmd_bench)
    return ap


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    raise SystemExit(main())
