"""rehab params [NODE]: the parameters every node declares."""
from __future__ import annotations

import argparse
import json
import sys

NODE_MODULES = {
    "plant": "rehab_hw_sim.plant_node",
    "controller": "rehab_control.controller_node",
    "interpolator": "rehab_control.interpolator_node",
    "recorder": "rehab_bag.recorder_node",
    "player": "rehab_bag.player_node",
    "pstil_evaluator": "rehab_control.pstil_evaluator_node",
    "robot_state_broadcaster": "rehab_hw_sim.robot_state_broadcaster_node",
    "hmi": "rehab_hmi.hmi_node",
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


def register(sub) -> None:
    s = sub.add_parser("params", help="the parameters every node declares")
    s.add_argument("node", nargs="?", default=None)
    s.set_defaults(func=cmd_params)
