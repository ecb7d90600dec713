"""rehab analyze BAG: tracking and torque indices of a recorded bag."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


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


def register(sub) -> None:
    s = sub.add_parser("analyze", help="tracking and torque indices of a recorded bag")
    s.add_argument("bag")
    s.add_argument("--json", action="store_true", help="one JSON object on stdout and nothing else")
    s.add_argument("--after", type=float, default=9.0, help="mae_after_rad counts errors after S seconds")
    s.set_defaults(func=cmd_analyze)
