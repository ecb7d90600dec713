"""rehab sim NODESET | --robot URDF: the node set's cores in-process, without ROS
(fast, for parameter sweeps); prints the same indices as `rehab analyze`.

What it reports is what happened in the run: the plant's safety events (a
safe hold or an emergency stop is a fault, as the plant's ERROR on
/diagnostics is in a graph run), the torque the plant applied (the next
state's effort, after saturation and the safety layer: what the graph's
analysis takes), and one line when the model produced non-finite states.
"""
from __future__ import annotations

import json
import sys

import numpy as np

TORQUE_SOURCE = "in-process plant effort (applied)"
TRACKING_KEYS = ("mae_rad", "sae_rad", "rms_rad", "mae_after_rad")


def faults_of(events: list[tuple[float, str]]) -> list[tuple[float, str]]:
    """The safety events that are faults (a safe hold or an emergency stop; a reset is not)."""
    return [(t, what) for t, what in events if not what.startswith("reset")]


def first_non_finite(run) -> tuple[float, str] | None:
    """(time, joint) of the first non-finite position or velocity, or None."""
    bad = ~(np.isfinite(run.q) & np.isfinite(run.v))
    if not bad.any():
        return None
    k, j = np.argwhere(bad)[0]
    return float(run.t[k]), run.joint_names[int(j)]


def summary_of(run, name: str, after_s: float) -> dict:
    """The indices of `run` as `rehab analyze` gives them: tracking over every step,
    torque over the applied torque of steps 0..N-1."""
    from rehab_analysis.metrics import joint_indices

    e = run.q - run.qd
    tracking = joint_indices(run.t, e, np.zeros_like(e), after_s)
    applied = run.tau_applied if run.tau_applied is not None else run.tau[:-1]
    torque = joint_indices(run.t[:-1], e[:-1], applied, min(after_s, float(run.t[-2])))
    idx = {k: (tracking[k] if k in TRACKING_KEYS else torque[k]) for k in tracking}
    events = list(run.extras.get("safety_events", []))
    return {"bag": f"in-process:{name}", "duration_s": float(run.t[-1]), "samples": int(run.t.size),
            "joints": run.joint_names, "per_joint": {j: {k: v[i] for k, v in idx.items()}
                                                     for i, j in enumerate(run.joint_names)},
            "after_s": after_s, "faults": len(faults_of(events)),
            "safety_events": [{"t_s": t, "event": what} for t, what in events],
            "topics": {}, "torque_source": TORQUE_SOURCE}


def after_of(args, ns) -> float:
    """--after, else 9 s (the papers' sets), else for --robot the end of the plan's first repetition."""
    if args.after is not None:
        return float(args.after)
    if getattr(args, "robot", None):
        times = ns.node("interpolator").parameters.get("plan_times_s") or [0.0]
        return float(times[-1])
    return 9.0


def cmd_sim(args) -> int:
    from rehab_analysis.bag_analysis import format_summary
    from rehab_tools.commands.up import nodeset_of
    from rehab_tools.inprocess import run_inprocess
    from rehab_tools.nodeset import NodeSetError

    def log(msg: str) -> None:
        print(msg, file=sys.stderr, flush=True)

    try:
        ns = nodeset_of(args, log)
        run = run_inprocess(ns, args.duration, args.set)
    except (NodeSetError, ValueError) as exc:
        print(f"rehab sim: {exc}", file=sys.stderr)
        return 2
    bad = first_non_finite(run)
    if bad is not None:
        t, joint = bad
        msg = (f"the model produced non-finite states (joint {joint} at t = {t:.3f} s): the plant's dynamics "
               "diverged - check the URDF's inertias and limits, or the gains")
        if args.json:
            print(json.dumps({"bag": f"in-process:{ns.name}", "ok": False, "error": msg}))
        print(f"rehab sim: {msg}", file=sys.stderr)
        return 1
    result = summary_of(run, ns.name, after_of(args, ns))
    if args.json:
        print(json.dumps(result))
    else:
        print(format_summary(result))
        for ev in result["safety_events"]:
            print(f"safety event at t = {ev['t_s']:.3f} s: {ev['event']}")
    return 0


def register(sub) -> None:
    from rehab_tools.commands.up import add_robot_arguments

    s = sub.add_parser("sim", help="run a node set's cores in-process (no ROS), print the indices")
    s.add_argument("nodeset", nargs="?", default=None)
    s.add_argument("--duration", type=float, default=None)
    s.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    s.add_argument("--after", type=float, default=None,
                   help="mae_after_rad counts errors after S seconds (default 9; --robot: after the first repetition)")
    s.add_argument("--json", action="store_true")
    add_robot_arguments(s)
    s.set_defaults(func=cmd_sim, command="sim")

