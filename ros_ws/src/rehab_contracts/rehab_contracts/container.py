"""container: several of the stack's nodes in one process, like rclcpp's
component container; holding the whole loop, it runs it managed.

    container --node plant=rehab_hw_sim.plant_node:PlantNode \\
              --node controller=rehab_control.controller_node:ControllerNode \\
              [--unmanaged] --ros-args --params-file loop.params.yaml

Each ``--node NAME=MODULE:CLASS`` is created with that name (the params
file holds one section per node name, as for separate processes); its
topics, parameters and services are the same as when it runs alone under
``ros2 run``. The nodes share one rclpy context (one DDS participant) and one
EventsExecutor. When they include the loop's roles (a hardware node, an
interpolator, a controller: ``loop_role``), a
:class:`~rehab_contracts.loop_manager.LoopManager` runs the loop: one
thread, read → interpolator → evaluator → controller → safety → write per
period on typed state, the executor in a thread of its own
(``--unmanaged``: every node on its own through DDS, for comparison). An
exception in any node's callback is contained and named, and the plant
enters its safe hold; the process goes on, so the plant keeps its limb safe
and the session keeps recording.
"""
from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Callable
from typing import Any

from rehab_contracts.loop_manager import REQUIRED, LoopManager
from rehab_contracts.node_main import run_nodes


def load_class(spec: str) -> type:
    """'package.module:Class' -> the class (a clear error otherwise)."""
    module, sep, name = spec.partition(":")
    if not sep or not module or not name:
        raise ValueError(f"node class must be 'package.module:Class', got {spec!r}")
    try:
        return getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"cannot load node class {spec!r}: {exc}") from exc


def parse(argv: list[str]) -> tuple[list[tuple[str, type]], bool, list[str]]:
    own, ros = (argv[: argv.index("--ros-args")], argv[argv.index("--ros-args"):]) if "--ros-args" in argv \
        else (argv, [])
    ap = argparse.ArgumentParser(prog="container", description=__doc__.split("\n\n")[0])
    ap.add_argument("--node", action="append", default=[], metavar="NAME=MODULE:CLASS", required=True)
    ap.add_argument("--unmanaged", action="store_true", help="no loop manager: the loop through DDS only")
    a = ap.parse_args(own)
    nodes = []
    for item in a.node:
        name, sep, spec = item.partition("=")
        if not sep or not name:
            ap.error(f"--node {item!r}: expected NAME=MODULE:CLASS")
        nodes.append((name, load_class(spec)))
    if len({n for n, _ in nodes}) != len(nodes):
        ap.error("node names must be unique in a container")
    return nodes, not a.unmanaged, ros


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        nodes, direct, ros = parse(argv)
    except ValueError as exc:
        print(f"container: {exc}", file=sys.stderr)
        return 2
    roles = {getattr(c, "loop_role", None) for _, c in nodes}
    manager = LoopManager() if direct and REQUIRED <= roles else None
    made: list[Any] = []

    def factory(name: str, cls: type) -> Callable[[], Any]:
        def make() -> Any:
            try:
                node = cls(node_name=name)
            except ValueError as exc:
                raise ValueError(f"node '{name}': {exc}") from exc
            made.append(node)
            return node
        return make

    return run_nodes([factory(n, c) for n, c in nodes], [sys.argv[0], *ros], bus=manager)


if __name__ == "__main__":
    raise SystemExit(main())
