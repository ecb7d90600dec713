"""rehab bench: benchmarks that print figures."""
from __future__ import annotations

import argparse
import sys


def cmd_bench(args: argparse.Namespace) -> int:
    from rehab_hmi.bench.loop import run_loop_bench

    if not args.loop:
        print("rehab bench: choose a benchmark (--loop)", file=sys.stderr)
        return 2
    report = run_loop_bench(steps=args.steps, duration_s=args.duration, json_out=args.json)
    return 0 if report.get("ok", False) else 1


def register(sub) -> None:
    s = sub.add_parser("bench", help="benchmarks that print figures")
    s.add_argument("--loop", action="store_true", help="transport round trip and lockstep steps per second")
    s.add_argument("--steps", type=int, default=3000, help="round trips for the transport figure")
    s.add_argument("--duration", type=float, default=10.0, help="simulated seconds of the lockstep run")
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=cmd_bench)
