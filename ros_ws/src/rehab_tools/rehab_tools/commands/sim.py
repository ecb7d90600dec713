"""rehab sim NODESET: the node set's cores in-process, without ROS (fast,
for parameter sweeps); prints the same indices as `rehab analyze`."""
from __future__ import annotations

import json
import sys


def cmd_sim(args) -> int:
    from rehab_analysis.bag_analysis import format_summary
    from rehab_analysis.metrics import joint_indices
    from rehab_tools.inprocess import run_inprocess
    from rehab_tools.nodeset import NodeSetError, load_nodeset

    try:
        ns = load_nodeset(args.nodeset)
        run = run_inprocess(ns, args.duration, args.set)
    except (NodeSetError, ValueError) as exc:
        print(f"rehab sim: {exc}", file=sys.stderr)
        return 2
    idx = joint_indices(run.t, run.q - run.qd, run.tau, args.after)
    per_joint = {j: {k: v[i] for k, v in idx.items()} for i, j in enumerate(run.joint_names)}
    result = {"bag": f"in-process:{ns.name}", "duration_s": float(run.t[-1]), "samples": int(run.t.size),
              "joints": run.joint_names, "per_joint": per_joint, "after_s": args.after, "faults": 0,
              "topics": {}, "torque_source": "in-process command"}
    if args.json:
        print(json.dumps(result))
    else:
        print(format_summary(result))
    return 0


def register(sub) -> None:
    s = sub.add_parser("sim", help="run a node set's cores in-process (no ROS), print the indices")
    s.add_argument("nodeset")
    s.add_argument("--duration", type=float, default=None)
    s.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    s.add_argument("--after", type=float, default=9.0)
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=cmd_sim)
