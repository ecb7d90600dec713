"""rehab param list|get|set|describe: parameters of running nodes (like ``ros2 param``).

Through each node's parameter services (rcl_interfaces ListParameters,
GetParameters, SetParameters, DescribeParameters). ``rehab params`` (plural)
prints what the nodes *declare*, without a running graph.
"""
from __future__ import annotations

import argparse
import json
import sys


def _err(msg: str, code: int = 2) -> int:
    print(f"rehab param: {msg}", file=sys.stderr)
    return code


def cmd_list(args: argparse.Namespace, g) -> int:
    g.settle()
    nodes = [g.resolve_node(args.node)] if args.node else g.nodes()
    if not nodes:
        return _err("no nodes in the graph (is ROS_DOMAIN_ID the one of the running graph?)")
    for node in nodes:
        print(f"{node}:")
        try:
            names = g.list_parameters(node)
        except Exception as exc:  # noqa: BLE001 - a node without parameter services
            print(f"  ({exc})")
            continue
        for name in names:
            print(f"  {name}")
    return 0


def cmd_get(args: argparse.Namespace, g) -> int:
    node = g.resolve_node(args.node)
    values = g.get_parameters(node, args.names)
    if args.json:
        print(json.dumps({n: v for n, (_, v) in values.items()}))
    missing = 0
    for name, (kind, value) in values.items():
        if kind == "not set":
            missing += 1
            if not args.json:
                print(f"{name}: parameter not set")
        elif not args.json:
            print(f"{name}: {json.dumps(value)} ({kind})")
    return 1 if missing else 0


def cmd_set(args: argparse.Namespace, g) -> int:
    node = g.resolve_node(args.node)
    ok, reason = g.set_parameter(node, args.name, args.value)
    if ok:
        print(f"Set parameter {args.name} successful")
        return 0
    return _err(f"setting {args.name} on {node} failed: {reason or 'refused'}", 1)


def cmd_describe(args: argparse.Namespace, g) -> int:
    from rehab_tools.introspection import PARAMETER_TYPE_NAMES

    node = g.resolve_node(args.node)
    for d in g.describe_parameters(node, args.names):
        print(f"{d.name}:")
        print(f"  type: {PARAMETER_TYPE_NAMES.get(d.type, d.type)}")
        if d.description:
            print(f"  description: {d.description}")
        if d.additional_constraints:
            print(f"  constraints: {d.additional_constraints}")
        for r in d.floating_point_range:
            print(f"  range: [{r.from_value:g}, {r.to_value:g}]")
        for r in d.integer_range:
            print(f"  range: [{r.from_value}, {r.to_value}]")
        print(f"  read only: {str(d.read_only).lower()}")
    return 0


def cmd_param(args: argparse.Namespace, graph=None) -> int:
    """Run the action; ``graph`` is an open GraphClient to reuse (else one is made for the call)."""
    from rehab_tools.introspection import run_action

    return run_action("param", {"list": cmd_list, "get": cmd_get, "set": cmd_set, "describe": cmd_describe}, args, graph, interrupted_code=130)


def register(sub) -> None:
    s = sub.add_parser("param", help="parameters of running nodes: list, get, set, describe (like ros2 param)")
    s.add_argument("--discovery", type=float, default=3.0, help="wait at most this long for discovery [s]")
    acts = s.add_subparsers(dest="action", required=True)
    a = acts.add_parser("list", help="parameter names of one node or of every node")
    a.add_argument("node", nargs="?", default=None)
    a = acts.add_parser("get", help="values of parameters")
    a.add_argument("node")
    a.add_argument("names", nargs="+")
    a.add_argument("--json", action="store_true", help="one JSON object {name: value}")
    a = acts.add_parser("set", help="set a parameter (VALUE is YAML: 2.0, true, [1, 2], text)")
    a.add_argument("node")
    a.add_argument("name")
    a.add_argument("value")
    a = acts.add_parser("describe", help="type, description, range of parameters")
    a.add_argument("node")
    a.add_argument("names", nargs="+")
    for p in acts.choices.values():
        p.set_defaults(func=cmd_param)
