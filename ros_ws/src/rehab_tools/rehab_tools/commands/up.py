"""rehab up NODESET: run a node set, record it, analyse the bag."""
from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypedDict

if TYPE_CHECKING:
    from rehab_analysis.results import BagAnalysis


def _root() -> Path:
    import os

    return Path(os.environ.get("REHAB_ROOT", Path.cwd()))


class UpOutput(TypedDict):
    """``rehab up --json``: the bag, whether the run was clean, its problems, the bag's analysis."""

    bag: str
    ok: bool
    problems: list[str]
    #: None when the bag could not be analysed (the reason is in ``problems``)
    analysis: BagAnalysis | None


def fault_problems(summary: BagAnalysis) -> list[str]:
    """One problem per status name that reported ERROR on /diagnostics (the node's status name and its
    last message), after the count; [] without faults or without /diagnostics."""
    from rehab_analysis.streams.diagnostics import DIAG_ERROR

    faults = summary["faults"]
    if not faults:
        return []
    out = [f"{faults} fault(s) reported on /diagnostics (level ERROR)"]
    out += [f"fault: {d['name']}: {d['message']}" for d in summary["diagnostics"]["by_name"]
            if d["level"] >= DIAG_ERROR]
    return out


def nodeset_of(args: argparse.Namespace, log: Callable[[str], None] = print) -> Any:
    """The node set `args` name: a shipped set (or YAML file), or with ``--robot``
    the generic set for that URDF (:mod:`rehab_tools.robot_nodeset`); its
    derivation is logged. NodeSetError for both or neither."""
    from rehab_tools.nodeset import NodeSetError, load_nodeset

    if getattr(args, "robot", None):
        from rehab_contracts.urdf_description import LimitFill
        from rehab_tools.robot_nodeset import RobotExercise, describe, parse_settings, robot_nodeset

        if args.nodeset:
            raise NodeSetError(f"give a node set or --robot, not both ({args.nodeset!r} and --robot {args.robot})")
        ns, plan = robot_nodeset(args.robot, joints=_names(args.joints), start=args.start,
                                 exercise=parse_settings(args.robot_set, RobotExercise),
                                 fill=parse_settings(args.fill, LimitFill), pedal_frame=args.pedal_frame)
        for line in describe(plan):
            log(f"[rehab {args.command}] {line}")
        return ns
    if not args.nodeset:
        raise NodeSetError("name a node set (rehab nodesets) or give --robot URDF")
    return load_nodeset(args.nodeset)


def _names(items: list[str] | None) -> list[str] | None:
    out = [n for item in items or [] for n in item.replace(",", " ").split()]
    return out or None


def add_robot_arguments(s: Any) -> None:
    """``--robot`` and its options (rehab up, rehab sim)."""
    g = s.add_argument_group("your own robot (instead of a node set)")
    g.add_argument("--robot", default=None, metavar="URDF",
                   help="a fixed-base serial robot: URDF path, package://PKG/file.urdf or a built-in name; "
                        "runs the generic node set (README 'Your own robot')")
    g.add_argument("--joints", action="append", default=None, metavar="NAME[,NAME]",
                   help="joints the exercise moves (default: all; the others hold the start pose)")
    g.add_argument("--start", type=float, nargs="+", default=None, metavar="Q",
                   help="start pose, one value per joint [rad or m] (default: the URDF's zero inside the limits)")
    g.add_argument("--robot-set", action="append", default=[], metavar="NAME=VALUE",
                   help="exercise and gain settings: law, bandwidth_hz, damping_ratio, excursion_rad, excursion_m, "
                        "speed_share, repetitions, ... (rehab_tools/robot_nodeset.py RobotExercise)")
    g.add_argument("--fill", action="append", default=[], metavar="NAME=VALUE",
                   help="what a joint without limits gets: position_rad, position_m, velocity_rad_s, velocity_m_s, "
                        "effort_gravity_factor, effort_min (rehab_contracts/urdf_description.py LimitFill)")
    g.add_argument("--pedal-frame", default="", metavar="FRAME",
                   help="simulate a force sensor at this URDF frame (default: none)")


def cmd_up(args: argparse.Namespace) -> int:
    from rehab_analysis.bag_analysis import AnalysisError, analyze_bag, format_summary
    from rehab_tools.commands.sim import after_of
    from rehab_tools.nodeset import NodeSetError
    from rehab_tools.runner import default_bag_path, run_nodeset

    def log(msg: str) -> None:
        print(msg, file=sys.stderr if args.json else sys.stdout, flush=True)

    try:
        ns = nodeset_of(args, log)
        overrides = [*hardware_overrides(ns, args.hardware, args.can, args.hardware_config), *args.set]
        bag = Path(args.bag) if args.bag else default_bag_path(_root(), ns.name)
        result = run_nodeset(ns, duration_s=args.duration, mode=args.mode, bag=bag, overrides=overrides, log=log,
                             wall_timeout_s=args.wall_timeout, distributed=args.distributed,
                             domain_id=args.domain_id)
    except NodeSetError as exc:
        print(f"rehab up: {exc}", file=sys.stderr)
        return 2
    log(f"[rehab up] bag: {bag}  ({result.wall_s:.1f} s wall)")
    summary: BagAnalysis | None = None
    try:
        summary = analyze_bag(bag, after_s=after_of(args, ns))
    except AnalysisError as exc:
        result.problems.append(f"analysis: {exc}")
    if summary is not None:
        result.problems.extend(fault_problems(summary))
    if args.json:
        out: UpOutput = {"bag": str(bag), "ok": result.ok, "problems": result.problems, "analysis": summary}
        print(json.dumps(out, indent=None))
    else:
        if summary is not None:
            print(format_summary(summary))
        for p in result.problems:
            print(f"[rehab up] problem: {p}")
        print(f"[rehab up] {'OK' if result.ok else 'FAILED'}")
    return 0 if result.ok else 1


#: rehab up --hardware canopen: the emulated drives (--can virtual) or the driver on a real bus
CANOPEN_EMULATED = "rehab_hw_canopen.emulated:EmulatedCanopenHardware"
CANOPEN_DRIVER = "rehab_hw_canopen.driver:CanopenHardware"


def hardware_overrides(ns: Any, hardware: str, can: str | None, config: str | None) -> list[str]:
    """``--hardware``/``--can``/``--hardware-config`` as parameter overrides of
    the set's hardware node (its role, not its name): ``sim`` changes nothing;
    ``canopen`` runs CiA 402 drives, emulated on the simulated plant with
    ``--can virtual`` (the default) or on a real bus (``socketcan:can0``,
    ``loopback:PORT``), configured by ``--hardware-config`` or the shipped
    ``rehab_hw_canopen/config/<robot>.yaml``."""
    from rehab_tools.nodeset import NodeSetError

    if hardware == "sim":
        if can or config:
            raise NodeSetError("--can and --hardware-config need --hardware canopen")
        return []
    plant = next((n for n in ns.nodes if n.role == "hardware"), None)
    if plant is None:
        raise NodeSetError(f"node set '{ns.name}' has no hardware node (role: hardware)")
    bus = can or "virtual"
    if config is None:
        import rehab_hw_canopen  # type: ignore[import-untyped]

        robot = str(plant.parameters.get("robot", "zhang2011_leg"))
        path = Path(rehab_hw_canopen.__file__).resolve().parent / "config" / f"{Path(robot).stem}.yaml"
        if not path.is_file():
            raise NodeSetError(f"no CANopen configuration ships for robot '{robot}': give --hardware-config YAML")
        config = str(path)
    spec = CANOPEN_EMULATED if bus == "virtual" else CANOPEN_DRIVER
    out = [f"{plant.name}.hardware={spec}", f"{plant.name}.hardware_config={config}"]
    if bus != "virtual":
        out.append(f"{plant.name}.hardware_bus={bus}")
    return out


def register(sub: Any) -> None:
    s = sub.add_parser("up", help="run a node set, record it, analyse the bag")
    s.add_argument("nodeset", nargs="?", default=None, help="node set name (rehab nodesets) or a YAML file")
    s.add_argument("--duration", type=float, default=None, help="simulated seconds (default: the set's)")
    s.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    s.add_argument("--bag", default=None, help="bag directory to create (default bags/<set>_<date-time>)")
    s.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="override a node parameter (NODE.NAME=VALUE for one node); repeatable")
    s.add_argument("--after", type=float, default=None,
                   help="mae_after_rad counts errors after S seconds (default 9; --robot: after the first repetition)")
    s.add_argument("--wall-timeout", type=float, default=None, help="give up after this many wall seconds")
    s.add_argument("--domain-id", type=int, default=None,
                   help="ROS domain id for the session (refused if another session holds it; default: a free one)")
    s.add_argument("--distributed", action="store_true",
                   help="one process per node, ignoring the set's composed processes (for comparison)")
    s.add_argument("--json", action="store_true", help="one JSON object on stdout")
    s.add_argument("--hardware", choices=("sim", "canopen"), default="sim",
                   help="the hardware below the plant's safety layer: sim (default) or CiA 402 drives over CANopen")
    s.add_argument("--can", default=None, metavar="BUS",
                   help="with --hardware canopen: virtual (emulated drives on the simulated plant, default), "
                        "socketcan:can0 (a real bus) or loopback:PORT (drives in another process)")
    s.add_argument("--hardware-config", default=None, metavar="YAML",
                   help="with --hardware canopen: the drives' configuration (default rehab_hw_canopen/config/"
                        "<robot>.yaml)")
    add_robot_arguments(s)
    s.set_defaults(func=cmd_up, command="up")
