"""Bring up a node set: each node in its own process, as ``ros2 run`` would.

There is no ``launch`` here, so the runner starts the installed executables
itself with ``--ros-args``, a params file per node, an isolated DDS domain,
records the session (the set's recorder node), waits for the plant to finish
its ``duration_s`` (or for Ctrl-C), then stops everything cleanly: SIGINT,
wait, then kill. The recorder is stopped last so it can drain its queues.
"""
from __future__ import annotations

import os
import signal
import subprocess
import time
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path

import yaml

from rehab_tools.nodeset import NodeSet, NodeSetError

RECORDER = ("rehab_bag", "recorder")
PLANT = ("rehab_hw_sim", "plant")


@dataclass
class NodeResult:
    name: str
    returncode: int | None
    log: Path
    died: bool = False      # exited before it was asked to stop, with an error


@dataclass
class RunResult:
    nodeset: str
    bag: Path | None
    logs: Path
    wall_s: float
    nodes: list[NodeResult] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.problems


def default_bag_path(root: Path, nodeset: str) -> Path:
    return root / "bags" / f"{nodeset}_{datetime.now():%Y%m%d_%H%M%S_%f}"


def isolated_env(domain_id: int | None = None) -> dict[str, str]:
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = env.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(domain_id)
    elif "ROS_DOMAIN_ID" not in env:
        env["ROS_DOMAIN_ID"] = str(1 + os.getpid() % 100)
    env["PYTHONUNBUFFERED"] = "1"
    return env


def run_nodeset(ns: NodeSet, *, duration_s: float | None, mode: str = "lockstep", bag: Path | None,
                overrides: list[str] | None = None, log=print, domain_id: int | None = None,
                stop_timeout_s: float = 10.0, wall_timeout_s: float | None = None) -> RunResult:
    """Run `ns` to completion and return what happened (never raises for a
    node's failure: that is in the result's problems)."""
    if mode not in ("lockstep", "realtime"):
        raise NodeSetError(f"--mode must be lockstep or realtime, not {mode!r}")
    ns.apply_overrides(list(overrides or []))
    duration = duration_s if duration_s is not None else ns.duration_s
    recorder = [n for n in ns.nodes if (n.package, n.executable) == RECORDER]
    plants = [n for n in ns.nodes if (n.package, n.executable) == PLANT]
    if bag is not None and not recorder:
        raise NodeSetError(f"node set '{ns.name}' has no recorder node; cannot record {bag}")
    if bag is not None and bag.exists():
        raise NodeSetError(f"bag directory {bag} exists already; choose another --bag")
    for n in plants:
        n.parameters["mode"] = mode
        if duration:
            n.parameters["duration_s"] = float(duration)
    for n in recorder:
        if bag is not None:
            n.parameters["bag_path"] = str(bag)
    for n in ns.nodes:
        if (n.package, n.executable) != PLANT:
            n.parameters.setdefault("use_sim_time", True)
    logs = (bag.parent / (bag.name + ".logs")) if bag is not None else Path(
        f"/tmp/rehab_{ns.name}_{os.getpid()}.logs")
    logs.mkdir(parents=True, exist_ok=True)
    if bag is not None:
        bag.parent.mkdir(parents=True, exist_ok=True)
    env = isolated_env(domain_id)

    commands = []
    for n in ns.nodes:
        exe = n.executable_path()
        params_file = logs / f"{n.name}.params.yaml"
        params_file.write_text(yaml.safe_dump({n.name: {"ros__parameters": n.parameters}}, sort_keys=True))
        commands.append((n, [str(exe), "--ros-args", "-r", f"__node:={n.name}", "--params-file", str(params_file)]))

    procs: dict[str, subprocess.Popen] = {}
    files = []
    t0 = time.monotonic()
    result = RunResult(ns.name, bag, logs, 0.0)
    interrupted = False
    try:
        # The recorder first, so it has subscribed before the plant starts.
        order = sorted(commands, key=lambda c: 0 if (c[0].package, c[0].executable) == RECORDER else 1)
        for n, cmd in order:
            f = open(logs / f"{n.name}.log", "wb")
            files.append(f)
            procs[n.name] = subprocess.Popen(cmd, stdout=f, stderr=subprocess.STDOUT, env=env,
                                             start_new_session=True)
        log(f"[rehab up] {ns.name}: {len(procs)} nodes ({', '.join(procs)}), {mode}, "
            f"{f'{duration:g} s' if duration else 'until Ctrl-C'}; ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']}; "
            f"logs {logs}")
        plant_names = {n.name for n in plants}
        while True:
            time.sleep(0.05)
            dead = {name: p.returncode for name, p in procs.items() if p.poll() is not None}
            bad = {name: rc for name, rc in dead.items() if name not in plant_names or rc != 0}
            if bad:
                for name, rc in bad.items():
                    result.problems.append(f"node '{name}' exited early with code {rc} (see {logs / (name + '.log')})")
                break
            if plant_names and plant_names <= set(dead):
                break  # every plant finished its duration
            if wall_timeout_s is not None and time.monotonic() - t0 > wall_timeout_s:
                result.problems.append(f"wall-clock timeout after {wall_timeout_s:g} s")
                break
    except KeyboardInterrupt:
        interrupted = True
        log("[rehab up] interrupted: stopping the node set")
    finally:
        early = {p for p in result.problems}
        _stop(procs, last=[n.name for n in recorder], timeout_s=stop_timeout_s, log=log)
        for f in files:
            f.close()
    result.wall_s = time.monotonic() - t0
    for n in ns.nodes:
        p = procs.get(n.name)
        rc = None if p is None else p.returncode
        died = any(f"node '{n.name}'" in e for e in early)
        result.nodes.append(NodeResult(n.name, rc, logs / f"{n.name}.log", died))
        if rc not in (0, None) and not died:
            result.problems.append(f"node '{n.name}' ended with code {rc} (see {logs / (n.name + '.log')})")
    if interrupted:
        result.problems.append("interrupted by the user")
    return result


def _stop(procs: dict[str, subprocess.Popen], last: list[str], timeout_s: float, log) -> None:
    """SIGINT every node (the recorder last), wait, then SIGKILL stragglers."""
    first = [n for n in procs if n not in last]
    for group in (first, last):
        for name in group:
            p = procs[name]
            if p.poll() is None:
                try:
                    p.send_signal(signal.SIGINT)
                except ProcessLookupError:
                    pass
        deadline = time.monotonic() + timeout_s
        for name in group:
            p = procs[name]
            try:
                p.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                log(f"[rehab up] node '{name}' did not stop on SIGINT; killing it")
                try:
                    os.killpg(p.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                p.wait()


