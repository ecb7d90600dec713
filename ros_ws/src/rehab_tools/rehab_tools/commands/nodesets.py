"""rehab nodesets: list the node sets."""
from __future__ import annotations

import argparse
import sys


def cmd_nodesets(args: argparse.Namespace) -> int:
    from rehab_tools.nodeset import list_nodesets, load_nodeset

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


def register(sub) -> None:
    s = sub.add_parser("nodesets", help="list the node sets")
    s.set_defaults(func=cmd_nodesets)
