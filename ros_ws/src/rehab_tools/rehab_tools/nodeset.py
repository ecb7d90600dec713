"""Node sets: which nodes to start, from which package, with which parameters.

A node set is a YAML file (``nodesets/<name>.yaml`` of this package)::

    name: zhang2011
    description: ...
    duration_s: 15.0
    nodes:
      plant: {package: rehab_hw_sim, executable: plant, parameters: {...}}
      ...
      arm: {package: my_driver, executable: arm, role: hardware}   # optional role
    processes:                 # optional: nodes that share one process
      loop: [plant, controller, interpolator]

Every node's executable is the console script ``ros2 run <package>
<executable>`` would start; its module ``<package>.<executable>_node``
declares the node's parameters up front in ``PARAMETERS``, which is how
``--set NAME=VALUE`` is checked before anything starts, and names its node
class in ``NODE_CLASS``, which is how a container loads it.

A node's *role* in the loop (``hardware``: the plant, whatever package
drives it; ``controller``, ``interpolator``, ``evaluator``, ``recorder``) is
its node class's ``loop_role`` or the set's ``role:`` key; the runner gives
the hardware node the session's ``--mode`` and ``--duration`` and starts the
others on its ``/clock`` (``use_sim_time``).

``processes`` composes nodes: each group runs in one container process
(``rehab_contracts`` ``container``) with the loop delivered in-process; the
other nodes run alone. ``rehab up --distributed`` ignores it.
"""
from __future__ import annotations

import importlib
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from rehab_contracts.loop_roles import ALL_ROLES


class NodeSetError(ValueError):
    """A node set file or an override that cannot be used."""


@dataclass
class NodeSpec:
    name: str
    package: str
    executable: str
    parameters: dict[str, Any] = field(default_factory=dict)
    declared_role: str | None = None

    @property
    def role(self) -> str | None:
        """The node's role in the loop: the set's ``role:``, else its class's ``loop_role``."""
        if self.declared_role:
            return self.declared_role
        try:
            cls = getattr(importlib.import_module(self.module), "NODE_CLASS", None)
        except ImportError:
            return None
        return getattr(cls, "loop_role", None)

    @property
    def module(self) -> str:
        return f"{self.package}.{self.executable}_node"

    def class_spec(self) -> str:
        """'module:Class' of the node, for a container."""
        try:
            mod = importlib.import_module(self.module)
        except ImportError as exc:
            raise NodeSetError(f"node '{self.name}': cannot import {self.module}: {exc}") from exc
        cls = getattr(mod, "NODE_CLASS", None)
        if cls is None:
            raise NodeSetError(f"node '{self.name}': {self.module} has no NODE_CLASS, it cannot be composed")
        return f"{self.module}:{cls.__name__}"

    def declared(self) -> dict[str, Any]:
        """The node's declared parameters and their defaults."""
        try:
            mod = importlib.import_module(self.module)
        except ImportError as exc:
            raise NodeSetError(f"node '{self.name}': cannot import {self.module}: {exc}") from exc
        return {p.name: p for p in getattr(mod, "PARAMETERS", [])}

    def executable_path(self) -> Path:
        """Where ``ros2 run`` finds the executable: <prefix>/lib/<package>/<executable>."""
        for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
            if not prefix:
                continue
            cand = Path(prefix) / "lib" / self.package / self.executable
            if cand.is_file() and os.access(cand, os.X_OK):
                return cand
        raise NodeSetError(
            f"node '{self.name}': executable {self.package}/{self.executable} not found on AMENT_PREFIX_PATH "
            "(did scripts/bootstrap build the workspace?)")


@dataclass
class NodeSet:
    name: str
    description: str
    nodes: list[NodeSpec]
    duration_s: float | None = None
    path: Path | None = None
    processes: dict[str, list[str]] = field(default_factory=dict)

    def node(self, name: str) -> NodeSpec:
        for n in self.nodes:
            if n.name == name:
                return n
        raise NodeSetError(f"node set '{self.name}' has no node '{name}' (nodes: {[n.name for n in self.nodes]})")

    def apply_overrides(self, overrides: list[str]) -> None:
        """Apply ``NAME=VALUE`` or ``NODE.NAME=VALUE`` overrides.

        A bare NAME goes to every node that declares it; it is an error when
        none does. VALUE is parsed as YAML (numbers, lists, booleans)."""
        if not overrides:
            return
        declared = {n.name: n.declared() for n in self.nodes}
        for item in overrides:
            if "=" not in item:
                raise NodeSetError(f"--set {item!r}: expected NAME=VALUE or NODE.NAME=VALUE")
            key, raw = item.split("=", 1)
            try:
                value = yaml.safe_load(raw) if raw != "" else ""
            except yaml.YAMLError as exc:
                raise NodeSetError(f"--set {item!r}: cannot parse the value: {exc}") from exc
            if isinstance(value, list):
                value = [float(v) if isinstance(v, int) and not isinstance(v, bool) else v for v in value]
            targets: list[NodeSpec]
            if "." in key and key.split(".", 1)[0] in declared:
                node_name, pname = key.split(".", 1)
                targets = [self.node(node_name)]
                if pname not in declared[node_name]:
                    raise NodeSetError(
                        f"--set {key}: node '{node_name}' has no parameter '{pname}' "
                        f"(it has: {', '.join(sorted(declared[node_name]))})")
            else:
                pname = key
                targets = [n for n in self.nodes if pname in declared[n.name]]
                if not targets:
                    raise NodeSetError(f"--set {key}: no node of '{self.name}' declares a parameter '{pname}'")
            for node in targets:
                spec = declared[node.name][pname]
                value = _coerce(value, spec.default, key)
                reason = spec.check(value)
                if reason:
                    raise NodeSetError(f"--set {key}: {reason}")
                node.parameters[pname] = value


def _coerce(value: Any, default: Any, key: str) -> Any:
    """Match the declared type (rclpy refuses an int for a double)."""
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise NodeSetError(f"--set {key}: expected true or false, got {value!r}")
        return value
    if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if isinstance(default, list):
        value = value if isinstance(value, list) else [value]
        if not default or isinstance(default[0], float):  # float arrays ([] is declared as one)
            bad = [v for v in value if isinstance(v, bool) or not isinstance(v, (int, float))]
            if bad:
                raise NodeSetError(f"--set {key}: expected numbers, got {bad[0]!r}")
            return [float(v) for v in value]
        return value
    if isinstance(default, (int, float)) and not isinstance(value, (int, float)):
        raise NodeSetError(f"--set {key}: expected a number, got {value!r}")
    if isinstance(default, str) and not isinstance(value, str):
        return str(value)
    return value


def nodeset_dirs() -> list[Path]:
    dirs = []
    env = os.environ.get("REHAB_NODESETS")
    if env:
        dirs.append(Path(env))
    dirs.append(Path(__file__).resolve().parents[1] / "nodesets")
    try:
        from ament_index_python.packages import get_package_share_directory

        dirs.append(Path(get_package_share_directory("rehab_tools")) / "nodesets")
    except Exception:  # noqa: BLE001 - not installed
        pass
    return [d for d in dirs if d.is_dir()]


def list_nodesets() -> dict[str, Path]:
    found: dict[str, Path] = {}
    for d in nodeset_dirs():
        for f in sorted(d.glob("*.yaml")):
            found.setdefault(f.stem, f)
    return found


def load_nodeset(name_or_path: str) -> NodeSet:
    path = Path(name_or_path)
    if not path.is_file():
        sets = list_nodesets()
        if name_or_path not in sets:
            raise NodeSetError(f"unknown node set '{name_or_path}'; known: {', '.join(sorted(sets)) or 'none'}")
        path = sets[name_or_path]
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise NodeSetError(f"{path}: not valid YAML: {exc}") from exc
    if not isinstance(data, dict) or not isinstance(data.get("nodes"), dict) or not data["nodes"]:
        raise NodeSetError(f"{path}: a node set needs a 'nodes' mapping")
    nodes = []
    for nname, spec in data["nodes"].items():
        if not isinstance(spec, dict) or "package" not in spec or "executable" not in spec:
            raise NodeSetError(f"{path}: node '{nname}' needs 'package' and 'executable'")
        params = spec.get("parameters") or {}
        if not isinstance(params, dict):
            raise NodeSetError(f"{path}: parameters of node '{nname}' must be a mapping")
        role = spec.get("role")
        if role is not None and role not in ALL_ROLES:
            raise NodeSetError(f"{path}: node '{nname}' has role {role!r}; roles are {', '.join(ALL_ROLES)}")
        nodes.append(NodeSpec(str(nname), str(spec["package"]), str(spec["executable"]), dict(params),
                              str(role) if role else None))
    duration = data.get("duration_s")
    processes = data.get("processes") or {}
    names = [n.name for n in nodes]
    if not isinstance(processes, dict) or not all(isinstance(v, list) and v for v in processes.values()):
        raise NodeSetError(f"{path}: 'processes' must map a process name to a list of node names")
    seen: set[str] = set()
    for pname, members in processes.items():
        unknown = [m for m in members if m not in names]
        if unknown:
            raise NodeSetError(f"{path}: process '{pname}' names unknown node(s) {unknown} (nodes: {names})")
        twice = seen.intersection(members)
        if twice:
            raise NodeSetError(f"{path}: node(s) {sorted(twice)} are in two processes")
        seen.update(members)
    return NodeSet(str(data.get("name", path.stem)), str(data.get("description", "")), nodes,
                   float(duration) if duration is not None else None, path,
                   {str(k): [str(m) for m in v] for k, v in processes.items()})
