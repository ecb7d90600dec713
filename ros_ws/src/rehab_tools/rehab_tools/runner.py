"""Bring up a node set: its processes, as ``ros2 run`` would start them.

There is no ``launch`` here, so the runner starts the installed executables
itself with ``--ros-args`` and a params file: each node alone, or the nodes
a set composes (``processes:``) together in one container process with the
loop delivered in-process. It isolates DDS (a domain id no other session on
this machine holds, loopback-only sockets: :mod:`rehab_tools.isolation`),
records the session (the set's recorder node), waits for the plant to
finish its ``duration_s`` (or for Ctrl-C, SIGTERM, SIGHUP), then stops
everything cleanly: SIGINT, wait, then kill, the recorder last so it drains.

A process that dies mid-session is a fault: the plant's process is told at
once (what died in the session's peer-fault file, then SIGUSR1:
:mod:`rehab_contracts.peer_fault`; the plant enters its safe hold and
records why), the runner waits for the plant to have done so, and only then
stops the rest.
"""
from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import threading
import time
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path

import yaml

from rehab_contracts.parent_watch import PARENT_PID_ENV
from rehab_contracts.peer_fault import PEER_DIED_SIGNAL, PEER_FAULT_FILE_ENV, PeerDeath, write_peer_deaths
from rehab_tools.isolation import DomainLease, isolated_env
from rehab_tools.nodeset import NodeSet, NodeSetError, NodeSpec

HARDWARE, RECORDER = "hardware", "recorder"     # roles (rehab_tools.nodeset)
CONTAINER = NodeSpec("container", "rehab_contracts", "container")
STOP_SIGNALS = (signal.SIGTERM, signal.SIGHUP)


@dataclass
class NodeResult:
    name: str               # the process: a node's name, or a container's process name
    returncode: int | None
    log: Path
    died: bool = False      # exited before it was asked to stop, with an error
    nodes: tuple[str, ...] = ()


@dataclass
class RunResult:
    nodeset: str
    bag: Path | None
    logs: Path
    wall_s: float
    nodes: list[NodeResult] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)
    domain_id: int | None = None

    @property
    def ok(self) -> bool:
        return not self.problems


@dataclass
class ProcessPlan:
    name: str
    nodes: list[NodeSpec]
    command: list[str] = field(default_factory=list)

    @property
    def has_plant(self) -> bool:
        return any(n.role == HARDWARE for n in self.nodes)

    @property
    def has_recorder(self) -> bool:
        return any(n.role == RECORDER for n in self.nodes)


class Stopped(Exception):
    """SIGTERM or SIGHUP reached the runner."""


def default_bag_path(root: Path, nodeset: str) -> Path:
    return root / "bags" / f"{nodeset}_{datetime.now():%Y%m%d_%H%M%S_%f}"


def plan_processes(ns: NodeSet, logs: Path, *, distributed: bool = False) -> list[ProcessPlan]:
    """One process per node, or per `processes` group of the set; the
    command lines with their params files written to `logs`."""
    groups = {} if distributed else ns.processes
    grouped = {m for members in groups.values() for m in members}
    plans = [ProcessPlan(pname, [ns.node(m) for m in members]) for pname, members in groups.items()]
    plans += [ProcessPlan(n.name, [n]) for n in ns.nodes if n.name not in grouped]
    for plan in plans:
        params_file = logs / f"{plan.name}.params.yaml"
        params_file.write_text(yaml.safe_dump({n.name: {"ros__parameters": n.parameters} for n in plan.nodes},
                                               sort_keys=True))
        if len(plan.nodes) == 1 and plan.name == plan.nodes[0].name:
            n = plan.nodes[0]
            plan.command = [str(n.executable_path()), "--ros-args", "-r", f"__node:={n.name}",
                            "--params-file", str(params_file)]
        else:
            plan.command = [str(CONTAINER.executable_path())]
            for n in plan.nodes:
                plan.command += ["--node", f"{n.name}={n.class_spec()}"]
            plan.command += ["--ros-args", "--params-file", str(params_file)]
    # The recorder first, so it has subscribed before the plant starts.
    return sorted(plans, key=lambda p: 0 if p.has_recorder else 1)


def prepare(ns: NodeSet, *, duration_s: float | None, mode: str, bag: Path | None,
            overrides: list[str] | None) -> float | None:
    """Check everything and set the parameters the runner owns, before
    anything starts (NodeSetError with one line otherwise)."""
    if mode not in ("lockstep", "realtime"):
        raise NodeSetError(f"--mode must be lockstep or realtime, not {mode!r}")
    if duration_s is not None and not duration_s > 0:
        raise NodeSetError(f"--duration must be a positive number of seconds, got {duration_s:g}")
    ns.apply_overrides(list(overrides or []))
    duration = duration_s if duration_s is not None else ns.duration_s
    recorder = [n for n in ns.nodes if n.role == RECORDER]
    if bag is not None and not recorder:
        raise NodeSetError(f"node set '{ns.name}' has no recorder node; cannot record {bag}")
    if bag is not None and bag.exists():
        raise NodeSetError(f"bag directory {bag} exists already; choose another --bag")
    if not any(n.role == HARDWARE for n in ns.nodes):
        raise NodeSetError(f"node set '{ns.name}' has no node with the role 'hardware' (a plant)")
    for n in ns.nodes:
        if n.role == HARDWARE:
            n.parameters["mode"] = mode
            if duration:
                n.parameters["duration_s"] = float(duration)
        else:
            n.parameters.setdefault("use_sim_time", True)
        if n.role == RECORDER and bag is not None:
            n.parameters["bag_path"] = str(bag)
    return duration


def session_logs(bag: Path) -> Path:
    """Where a session recording to `bag` writes its nodes' logs and parameter files: ``<bag>.logs`` beside it."""
    return bag.parent / (bag.name + ".logs")


def run_nodeset(ns: NodeSet, *, duration_s: float | None, mode: str = "lockstep", bag: Path | None,
                overrides: list[str] | None = None, log=print, domain_id: int | None = None,
                stop_timeout_s: float = 10.0, wall_timeout_s: float | None = None,
                distributed: bool = False, fault_grace_s: float = 3.0, lease: DomainLease | None = None,
                stop: threading.Event | None = None) -> RunResult:
    """Run `ns` to completion and return what happened (never raises for a
    node's failure: that is in the result's problems). `lease`: a domain the
    caller holds already (its own nodes join the graph); `stop`: set it to
    stop the node set (a set with no duration runs until then)."""
    duration = prepare(ns, duration_s=duration_s, mode=mode, bag=bag, overrides=overrides)
    logs = session_logs(bag) if bag is not None else Path(
        f"/tmp/rehab_{ns.name}_{os.getpid()}.logs")
    logs.mkdir(parents=True, exist_ok=True)
    if bag is not None:
        bag.parent.mkdir(parents=True, exist_ok=True)
    plans = plan_processes(ns, logs, distributed=distributed)
    with (contextlib.nullcontext(lease) if lease is not None else DomainLease(domain_id)) as lease:
        if lease.note:
            log(f"[rehab up] {lease.note}")
        env = isolated_env(lease.domain_id)
        env[PEER_FAULT_FILE_ENV] = str(logs / "peer_fault.txt")
        env[PARENT_PID_ENV] = str(os.getpid())      # the nodes stop when this process dies, even by SIGKILL
        result = RunResult(ns.name, bag, logs, 0.0, domain_id=lease.domain_id)
        _run(plans, env, result, log=log, mode=mode, duration=duration, stop_timeout_s=stop_timeout_s,
             wall_timeout_s=wall_timeout_s, fault_grace_s=fault_grace_s, stop=stop)
    return result


def _run(plans: list[ProcessPlan], env: dict[str, str], result: RunResult, *, log, mode: str,
         duration: float | None, stop_timeout_s: float, wall_timeout_s: float | None, fault_grace_s: float,
         stop: threading.Event | None = None) -> None:
    procs: dict[str, subprocess.Popen] = {}
    files = []
    t0 = time.monotonic()
    interrupted = None
    early: set[str] = set()

    def on_stop(signum, frame):  # noqa: ARG001
        raise Stopped(signal.Signals(signum).name)

    # SIGTERM/SIGHUP stop the session, and SIGINT is Ctrl-C even when the
    # runner was started with it ignored (a background job of a script), when
    # the runner owns the process's signals (its main thread; a study running
    # sessions from threads keeps its own)
    main_thread = threading.current_thread() is threading.main_thread()
    previous = {s: signal.signal(s, on_stop) for s in STOP_SIGNALS} if main_thread else {}
    if main_thread:
        previous[signal.SIGINT] = signal.signal(signal.SIGINT, signal.default_int_handler)
    plant_procs = [p.name for p in plans if p.has_plant]
    try:
        for plan in plans:
            f = open(result.logs / f"{plan.name}.log", "wb")  # noqa: SIM115 - closed in finally
            files.append(f)
            procs[plan.name] = subprocess.Popen(plan.command, stdout=f, stderr=subprocess.STDOUT, env=env,
                                                start_new_session=True)
        shape = ", ".join(p.name if len(p.nodes) == 1 and p.name == p.nodes[0].name
                          else f"{p.name}[{'+'.join(n.name for n in p.nodes)}]" for p in plans)
        log(f"[rehab up] {result.nodeset}: {len(procs)} processes ({shape}), {mode}, "
            f"{f'{duration:g} s' if duration else 'until Ctrl-C'}; ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']}; "
            f"logs {result.logs}")
        while True:
            time.sleep(0.02)
            dead = {name: p.returncode for name, p in procs.items() if p.poll() is not None}
            bad = {name: rc for name, rc in dead.items() if name not in plant_procs or rc != 0}
            if bad:
                for name, rc in bad.items():
                    early.add(name)
                    members = next(p.nodes for p in plans if p.name == name)
                    what = f"node '{name}'" if [n.name for n in members] == [name] else \
                        f"process '{name}' ({', '.join(n.name for n in members)})"
                    result.problems.append(f"{what} exited early with code {rc}{_last_line(result.logs, name)} "
                                           f"(see {result.logs / (name + '.log')})")
                deaths = [PeerDeath(name, tuple(n.name for n in plan.nodes), rc)
                          for plan in plans for name, rc in bad.items() if plan.name == name]
                _fault_to_plant(procs, plant_procs, deaths, Path(env[PEER_FAULT_FILE_ENV]), fault_grace_s, log)
                break
            if plant_procs and set(plant_procs) <= set(dead):
                break  # every plant finished its duration
            if stop is not None and stop.is_set():
                log(f"[rehab up] {result.nodeset}: stopped by its caller")
                break
            if wall_timeout_s is not None and time.monotonic() - t0 > wall_timeout_s:
                result.problems.append(f"wall-clock timeout after {wall_timeout_s:g} s")
                break
    except KeyboardInterrupt:
        interrupted = "Ctrl-C"
    except Stopped as exc:
        interrupted = str(exc)
    finally:
        if interrupted:
            log(f"[rehab up] {interrupted}: stopping the node set")
        for s, h in previous.items():
            signal.signal(s, h)
        recorders = [p.name for p in plans if p.has_recorder]
        _stop(procs, last=recorders, timeout_s=stop_timeout_s, log=log)
        for f in files:
            f.close()
    result.wall_s = time.monotonic() - t0
    for plan in plans:
        p = procs.get(plan.name)
        rc = None if p is None else p.returncode
        result.nodes.append(NodeResult(plan.name, rc, result.logs / f"{plan.name}.log", plan.name in early,
                                       tuple(n.name for n in plan.nodes)))
        if rc not in (0, None) and plan.name not in early:
            result.problems.append(f"process '{plan.name}' ended with code {rc} "
                                   f"(see {result.logs / (plan.name + '.log')})")
    if interrupted:
        result.problems.append(f"interrupted ({interrupted})")
    _recover_after_crash(plans, result, early, log)


def _recover_after_crash(plans: list[ProcessPlan], result: RunResult, early: set[str], log) -> None:
    """The recorder's process died: say so, recover the bag, and have the
    recovered bag say that the session ended in a crash."""
    dead = [p for p in plans if p.has_recorder and p.name in early]
    if not dead or result.bag is None or not result.bag.exists():
        return
    from rehab_bag.recover import RecoverError, recover_bag

    rc = next((n.returncode for n in result.nodes if n.name == dead[0].name), None)
    what = (f"process '{dead[0].name}' ({', '.join(n.name for n in dead[0].nodes)}) died with code {rc}"
            + (f" ({signal.Signals(-rc).name})" if rc is not None and rc < 0 else ""))
    # the recorder's writer process closes the bag itself once its pipe is gone (writer_process)
    end = time.monotonic() + 30.0
    while not (result.bag / "metadata.yaml").is_file() and time.monotonic() < end:
        time.sleep(0.05)
    try:
        rec = recover_bag(result.bag, ended=what)
    except RecoverError as exc:
        result.problems.append(f"{what}; the bag could not be recovered: {exc}")
        log(f"[rehab up] {what}; the bag could not be recovered: {exc}")
        return
    how = "closed by its writer" if rec.action == "closed" else "recovered"
    note = f"{what}; the bag was {how} ({rec.messages} messages) and records that the session ended in a crash"
    result.problems.append(note)
    log(f"[rehab up] {note}")


def _last_line(logs: Path, name: str) -> str:
    """The last line of a process's log, as ': <line>' (why it exited)."""
    try:
        lines = [ln for ln in (logs / f"{name}.log").read_text(errors="replace").splitlines() if ln.strip()]
    except OSError:
        return ""
    telling = [ln for ln in lines if not ln.startswith("[INFO]")] or lines   # the error, not the exit report
    return f": {telling[-1].strip()[:200]}" if telling else ""


def _fault_to_plant(procs: dict[str, subprocess.Popen], plant_procs: list[str], deaths: list[PeerDeath],
                    fault_file: Path, grace_s: float, log) -> None:
    """A process died: tell the plant now (what died, then the signal), and
    give it the time to reach and record its safe hold before anything is
    stopped."""
    dead = {d.process for d in deaths}
    alive = [n for n in plant_procs if n not in dead and procs[n].poll() is None]
    if alive:
        write_peer_deaths(fault_file, deaths)
    for name in alive:
        log(f"[rehab up] {'; '.join(d.describe() for d in deaths)}: the plant ({name}) goes to its safe hold")
        try:
            procs[name].send_signal(PEER_DIED_SIGNAL)
        except ProcessLookupError:
            pass
    if alive:
        time.sleep(min(grace_s, 0.5))


def _stop(procs: dict[str, subprocess.Popen], last: list[str], timeout_s: float, log) -> None:
    """SIGINT every process (the recorder last), wait, then SIGKILL stragglers."""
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
                log(f"[rehab up] process '{name}' did not stop on SIGINT; killing it")
                try:
                    os.killpg(p.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                p.wait()
