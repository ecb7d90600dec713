"""Faults tried as a tester would, on real processes (issue 11): the
installed executables brought up by the runner or by `rehab up`, then a
process killed, a SIGTERM, a second commander, a second session on the same
domain, an emergency stop of a few seconds. Each test reads what happened
from the bag and prints its figures (the README's fault table)."""
from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from fault_agent import IMPOSTOR_LAW

from rehab_analysis.bag_analysis import analyze_bag
from rehab_bag.reader import BagStream
from rehab_contracts.codes import SafetyState
from rehab_tools.isolation import DomainLease, isolated_env
from rehab_tools.nodeset import load_nodeset
from rehab_tools.runner import RunResult, run_nodeset, session_logs

ROOT = Path(__file__).resolve().parents[2]
AGENT = Path(__file__).resolve().parent / "fault_agent.py"
RATE = 1000.0
DOMAIN_LINE = re.compile(r"; ROS_DOMAIN_ID=(\d+);")   # the session line, not a note on a held domain


# ---------------------------------------------------------------- helpers
def node_pids(logs: Path) -> dict[int, str]:
    """pid -> command line of every process started for the session whose logs are `logs`."""
    out = {}
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            cmd = (proc / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if f"{logs}/" in cmd and ".params.yaml" in cmd:
            out[int(proc.name)] = cmd
    return out


def recorded_s(bag: Path) -> float:
    """Session time the plant's states in the bag being written cover so far
    [s] (its whole chunks; counted on /joint_states, since other topics, such
    as the interpolator's references, may run ahead of the plant)."""
    from rehab_bag.mcap_scan import scan_mcap

    for f in bag.glob("*.mcap"):
        try:
            scan = scan_mcap(f)
        except (OSError, ValueError):
            return 0.0
        ids = [cid for cid, (_, topic, _, _) in scan.channels.items() if topic == "/joint_states"]
        return sum(scan.counts.get(cid, 0) for cid in ids) / RATE
    return 0.0


def wait_until(predicate, timeout: float = 60.0, poll: float = 0.05) -> bool:
    """A condition with a generous timeout, never a fixed sleep."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(poll)
    return predicate()


def read_bag(bag: Path) -> dict:
    """The bag's states (step -> q, applied effort), references, the controller's commands (and
    how many other commands it recorded; an impostor's, sent with the controller's name and claim,
    step -> their efforts), safety statuses."""
    got: dict = {"q": {}, "effort": {}, "ref": {}, "cmd": {}, "foreign_cmds": 0, "impostor": {}, "safety": [],
                 "diag_errors": 0}
    with BagStream(bag) as b:
        for topic, _, m in b.decoded(["/joint_states", "/rehab/reference", "/rehab/command", "/rehab/safety",
                                      "/diagnostics"]):
            if topic == "/joint_states":
                k = round((m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec) * 1e-9 * RATE)
                got["q"][k], got["effort"][k] = np.array(m.position), np.array(m.effort)
            elif topic == "/rehab/reference":
                got["ref"][int(m.step)] = np.array(m.position)
            elif topic == "/rehab/command":
                if m.law == IMPOSTOR_LAW:
                    got["impostor"].setdefault(int(m.step), []).append(np.array(m.effort))
                    got["foreign_cmds"] += 1
                elif m.commander == "controller":
                    got["cmd"][int(m.step)] = (m.commander, np.array(m.effort), m.law)
                else:
                    got["foreign_cmds"] += 1
            elif topic == "/rehab/safety":
                got["safety"].append(m)
            else:
                got["diag_errors"] += sum(1 for s in m.status if s.level == 2)
    return got


def first_state(safety: list, state: SafetyState, after_step: int = -1):
    return next((s for s in safety if s.state == int(state) and s.step > after_step), None)


class Agent:
    """fault_agent.py started from the runner's log line, in the session's domain."""

    def __init__(self, *args: str) -> None:
        self.args = args
        self.proc: subprocess.Popen | None = None
        self.domain: int | None = None

    def log(self, line: str) -> None:
        m = DOMAIN_LINE.search(line)
        if m and self.proc is None:
            self.domain = int(m.group(1))
            self.proc = subprocess.Popen([sys.executable, str(AGENT), *self.args], env=isolated_env(self.domain),
                                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def result(self) -> dict:
        assert self.proc is not None, "the session never logged its domain id"
        out, err = self.proc.communicate(timeout=60)
        assert self.proc.returncode == 0, out + err
        return json.loads(out.strip().splitlines()[-1])

    def kill(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()


def run_with_agent(bag: Path, agent_args: tuple[str, ...], duration_s: float, wall_timeout_s: float,
                   distributed: bool = False, mode: str = "lockstep") -> tuple[RunResult, dict]:
    """zhang2011 for `duration_s` (lockstep unless `mode`) recording to `bag`, fault_agent.py `agent_args` in
    its domain: the run's result and the agent's."""
    agent = Agent(*agent_args)
    try:
        res = run_nodeset(load_nodeset("zhang2011"), duration_s=duration_s, mode=mode, bag=bag, log=agent.log,
                          wall_timeout_s=wall_timeout_s, distributed=distributed)
        return res, agent.result()
    finally:
        agent.kill()


def rehab_up(*args: str, env: dict | None = None) -> subprocess.Popen:
    """`rehab up ARGS` as a process; by default without ROS_DOMAIN_ID (it picks a free domain)."""
    if env is None:
        env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}
    return subprocess.Popen([sys.executable, "-m", "rehab_tools.cli", "up", *args], cwd=ROOT, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)


def rehab_up_zhang2011(bag: Path, layout: str) -> subprocess.Popen:
    """`rehab up zhang2011` for 60 s recording to `bag`, its nodes composed or distributed (`layout`)."""
    extra = ["--distributed"] if layout == "distributed" else []
    return rehab_up("zhang2011", "--duration", "60", "--bag", str(bag), *extra)


@pytest.fixture(autouse=True)
def free_domain(monkeypatch):
    """Sessions run here pick a domain no other session holds (not the test run's own)."""
    monkeypatch.delenv("ROS_DOMAIN_ID", raising=False)


# ---------------------------------------------------------------- (a) a killed commander
def test_killed_controller_ends_in_safe_hold_recorded(tmp_path):
    """Distributed zhang2011, lockstep: SIGKILL the controller's process mid-session.
    The plant holds the leg (SAFE_HOLD, reason naming the commander), the bag says so
    and the analysis counts the fault."""
    bag = tmp_path / "killed"
    logs = session_logs(bag)
    killed: dict = {}

    def killer() -> None:
        end = time.monotonic() + 60
        while time.monotonic() < end:
            pids = [p for p, c in node_pids(logs).items() if "controller.params.yaml" in c]
            log = logs / "controller.log"
            if pids and log.is_file() and "granted" in log.read_text(errors="replace"):
                wait_until(lambda: recorded_s(bag) >= 1.0)      # a second of the session recorded
                os.kill(pids[0], signal.SIGKILL)
                killed["t"] = time.time()
                return
            time.sleep(0.05)

    t = threading.Thread(target=killer, daemon=True)
    t.start()
    res = run_nodeset(load_nodeset("zhang2011"), duration_s=60.0, bag=bag, log=lambda m: None, distributed=True,
                      wall_timeout_s=90)
    t.join(timeout=5)
    assert "t" in killed, "the controller was never killed"
    assert any("controller" in p and "exited early" in p for p in res.problems), res.problems
    got = read_bag(bag)
    last_cmd = max(got["cmd"])
    hold = first_state(got["safety"], SafetyState.SAFE_HOLD)
    assert hold is not None, [(s.step, s.state_name, s.reason) for s in got["safety"][-5:]]
    assert "commander" in hold.reason and "controller" in hold.reason, hold.reason
    assert hold.commander_faults >= 1
    # in lockstep the plant steps only on a command or in its hold: every step before the hold was
    # answered, and what it applied is in /joint_states (effort). The bag's own copy of the commands may
    # lack the tail the killed process had sent but not yet delivered to the recorder (a dead DDS writer's
    # unacknowledged samples are gone with it; seen in CI: 8); up to that tail none is missing.
    periods = int(hold.step) - (last_cmd + 1)
    summary = analyze_bag(bag, after_s=0.5)
    assert summary["faults"] >= 1
    steps = sorted(got["q"])
    lost = steps[-1] + 1 - len(steps)
    logged = re.search(r"\[ERROR\] \[(\d+\.\d+)\] \[plant\]: commander lost", (logs / "plant.log").read_text())
    latency_ms = (float(logged.group(1)) - killed["t"]) * 1e3 if logged else float("nan")
    print(f"\nkilled controller: last command for step {last_cmd}, safe hold at step {hold.step} "
          f"({periods} period(s) after the last command recorded, {latency_ms:.0f} ms of wall time after the kill; "
          f"reason: {hold.reason!r}); "
          f"{steps[-1] - hold.step} hold-torque steps until the runner stopped the plant; "
          f"/joint_states lost {lost}; faults {summary['faults']}")
    assert periods >= 0
    gaps = [k for k in range(min(got["cmd"]), last_cmd + 1) if k not in got["cmd"]]
    assert not gaps, f"commands missing from the bag mid-stream: {gaps[:20]}"
    assert lost == 0
    # entering the hold while the leg moves: no torque step (53-67 N m in one period before);
    # effort[k] is what was applied over step k-1
    eff = got["effort"]
    k_h = int(hold.step)
    entry = np.array([eff[k] for k in range(k_h - 2, k_h + 300) if k in eff])
    driving = np.array([eff[k] for k in range(k_h - 500, k_h - 2) if k in eff])
    entry_step = np.abs(np.diff(entry, axis=0)).max(axis=0)
    driving_step = np.abs(np.diff(driving, axis=0)).max(axis=0)
    speed = max(float(np.max(np.abs(got["q"][k] - got["q"][k - 1]))) * RATE for k in range(k_h + 1, steps[-1])
                if k in got["q"] and k - 1 in got["q"]) if steps[-1] > k_h + 1 else 0.0
    print(f"entering the hold: largest torque change per period {entry_step} N m (while tracking {driving_step}); "
          f"peak joint speed in the hold {speed:.3f} rad/s (limit 3)")
    assert np.all(entry_step <= 10.0), entry_step      # 5 % of the leg's 200 N m
    # the leg was held where it was when the commander died
    q_hold = got["q"][int(hold.step)]
    assert np.all(np.abs(got["q"][steps[-1]] - q_hold) < 0.05)


# ---------------------------------------------------------------- (a') the composed loop killed
def test_killed_composed_loop_leaves_its_bag_recoverable_to_the_last_chunk(tmp_path):
    """SIGKILL of the one process of a composed lockstep session (recorder, plant,
    controller, interpolator): what the recorder had written is recovered, up to
    the last chunk (0.1 s) before the kill."""
    from rehab_bag.recover import recover_bag

    bag = tmp_path / "killed_loop"
    logs = session_logs(bag)

    def killer() -> None:
        end = time.monotonic() + 60
        while time.monotonic() < end:
            pids = list(node_pids(logs))
            if pids and any(bag.glob("*.mcap")):
                wait_until(lambda: recorded_s(bag) >= 2.0)      # two seconds of the session recorded
                os.kill(pids[0], signal.SIGKILL)
                return
            time.sleep(0.05)

    t = threading.Thread(target=killer, daemon=True)
    t.start()
    res = run_nodeset(load_nodeset("zhang2011"), duration_s=60.0, bag=bag, log=lambda m: None, wall_timeout_s=90)
    t.join(timeout=5)
    assert any("loop" in p and "exited early" in p for p in res.problems), res.problems
    rec = recover_bag(bag)
    states, clock = [], []
    with BagStream(bag) as b:
        for topic, _, m in b.decoded(["/joint_states", "/clock"]):
            stamp = m.header.stamp if topic == "/joint_states" else m.clock
            (states if topic == "/joint_states" else clock).append(stamp.sec + stamp.nanosec * 1e-9)
    # /clock reaches the recorder over DDS as it is published: how far the plant had come
    print(f"\nkilled composed loop: {rec.messages} messages recovered; /joint_states "
          f"up to {max(states, default=0.0):.3f} s of {max(clock):.3f} s reached ({len(states)} states)")
    assert len(states) > 1000
    assert max(states) >= max(clock) - 0.2


# ---------------------------------------------------------------- (b) SIGTERM to rehab up
@pytest.mark.parametrize("layout, sig", [("composed", signal.SIGTERM), ("distributed", signal.SIGTERM),
                                         ("composed", signal.SIGHUP), ("distributed", signal.SIGINT)])
def test_sigterm_to_rehab_up_stops_every_node_and_closes_the_bag(tmp_path, layout, sig):
    from rosbags.highlevel import AnyReader

    from rehab_bag.typestore import rehab_typestore

    bag = tmp_path / f"term_{layout}_{sig.name}"
    logs = session_logs(bag)
    p = rehab_up_zhang2011(bag, layout)
    try:
        end = time.monotonic() + 60
        while time.monotonic() < end and not any(bag.glob("*.mcap")):
            time.sleep(0.1)
        pids = node_pids(logs)
        assert pids, "no node process started"
        assert wait_until(lambda: recorded_s(bag) >= 0.3), "the session did not start recording"   # 300 states
        p.send_signal(sig)
        out, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
    wait_until(lambda: not node_pids(logs), timeout=10)
    alive = node_pids(logs)
    assert alive == {}, alive
    assert ("Ctrl-C" if sig == signal.SIGINT else sig.name) in out + err
    assert (bag / "metadata.yaml").is_file()
    with AnyReader([bag], default_typestore=rehab_typestore()) as r:
        counts = {c.topic: c.msgcount for c in r.connections}
        total = sum(1 for _ in r.messages())
    assert counts["/joint_states"] > 100 and total == sum(counts.values())
    got = read_bag(bag)
    steps = sorted(got["q"])
    print(f"\n{sig.name} to rehab up ({layout}, {len(pids)} node process(es)): all ended, bag closed, "
          f"{counts['/joint_states']} states, /joint_states lost {steps[-1] + 1 - len(steps)}, "
          f"last safety {got['safety'][-1].state_name} {got['safety'][-1].reason!r}")
    assert steps[-1] + 1 == len(steps)
    last = got["safety"][-1]       # the bag says the session was stopped, the leg held
    assert last.state == int(SafetyState.SAFE_HOLD) and "stopped" in last.reason, (last.state_name, last.reason)


# (c) a second commander process: tests/graph/test_fault_matrix.py floods /rehab/command in every
# (layout, mode) cell with the criteria this file had (no step won, every command counted, the holder
# costs nothing).


# ---------------------------------------------------------------- (d) domain ids
def test_two_sessions_get_different_domains_and_a_held_one_is_refused(tmp_path):
    env = dict(os.environ)
    ps = [rehab_up("zhang2011", "--duration", "0.3", "--bag", str(tmp_path / f"s{i}")) for i in range(2)]
    outs = [p.communicate(timeout=120) for p in ps]
    domains = []
    for p, (out, err) in zip(ps, outs, strict=True):
        assert p.returncode == 0, out + err
        domains.append(int(DOMAIN_LINE.search(out).group(1)))
    assert domains[0] != domains[1], domains
    with DomainLease() as held:
        # asked for by number: refused, one line, nothing started
        p = rehab_up("zhang2011", "--duration", "0.3", "--bag", str(tmp_path / "refused"),
                     "--domain-id", str(held.domain_id))
        out, err = p.communicate(timeout=60)
        # exported: not shared either, the session takes a free domain and says so
        q = rehab_up("zhang2011", "--duration", "0.3", "--bag", str(tmp_path / "moved"),
                     env=dict(env, ROS_DOMAIN_ID=str(held.domain_id)))
        qout, qerr = q.communicate(timeout=120)
    print(f"\ntwo sessions at once: domains {domains}; domain {held.domain_id} held -> exit {p.returncode}: "
          f"{err.strip()!r}")
    assert p.returncode == 2
    assert len(err.strip().splitlines()) == 1 and "in use" in err and "Traceback" not in err
    assert not (tmp_path / "refused").exists()
    assert q.returncode == 0, qout + qerr
    assert f"ROS_DOMAIN_ID={held.domain_id} is held" in qout
    assert int(DOMAIN_LINE.findall(qout)[-1]) != held.domain_id


# ---------------------------------------------------------------- (e) a stop of several seconds
def test_long_estop_in_a_composed_session_resumes_bumplessly(tmp_path):
    """Composed lockstep zhang2011: e-stop at 5 s (after a whole 4 s circle), held
    2.5 s, reset; 3 s more."""
    bag = tmp_path / "estop"
    res, stop = run_with_agent(bag, ("estop", "--after-step", "5000", "--hold", "2.5"), 11.0, 120)
    got = read_bag(bag)
    safety = got["safety"]
    estop = first_state(safety, SafetyState.ESTOP)
    assert estop is not None
    k_stop = int(estop.step)
    back = next(s for s in safety if s.step >= k_stop and s.state == int(SafetyState.OK))
    k_reset = int(back.step)
    after_faults = [s for s in safety if s.step > k_reset and s.state in (SafetyState.SAFE_HOLD, SafetyState.ESTOP)]
    eff, q, ref = got["effort"], got["q"], got["ref"]
    k_end = max(eff)
    assert k_end >= k_reset + 2000, (k_reset, k_end)
    before = np.array([eff[k] for k in range(k_stop - 4000, k_stop)])     # the circle's last period before the stop
    first = np.array([eff[k] for k in range(k_reset + 1, k_reset + 201)])           # applied over the first 0.2 s
    blend = 500
    err = np.array([np.abs(q[k] - ref[k]) for k in range(k_reset + blend, k_reset + blend + 1000)])
    recovered = next((i for i in range(len(err)) if np.all(err[i:] < 0.05)), None)
    peak_before, peak_after = np.abs(before).max(axis=0), np.abs(first).max(axis=0)
    step_before = np.abs(np.diff(before, axis=0)).max(axis=0)
    step_after = np.abs(np.diff(np.array([eff[k] for k in range(k_reset + 1, k_reset + 1001)]), axis=0)).max(axis=0)
    print(f"\ne-stop answered in {stop['stop_rtt_ms']:.0f} ms, reset in {stop['reset_rtt_ms']:.0f} ms; held "
          f"{k_reset - k_stop} steps: peak |tau| before {peak_before} N m, first 0.2 s after the reset {peak_after} N m; largest change "
          f"per period before {step_before}, after {step_after}; |e| < 0.05 rad from {recovered} ms after the blend "
          f"(max {err.max(axis=0)} rad); safe holds/stops after the reset {len(after_faults)}")
    assert res.ok, res.problems
    frozen = {got["cmd"][k][2] for k in range(k_stop + 5, k_reset - 5)}
    assert frozen == {"computed_torque_rbf:frozen"}, frozen      # the controller froze while stopped
    assert after_faults == []
    assert np.all(peak_after <= 1.05 * peak_before + 0.5), (peak_after, peak_before)   # the pre-stop envelope
    # the plant's reset ramp governs the resume's speed (README "Safety"): the knee, which the
    # resumed reference drives at up to three times its tracking speed, stays within 0.7 of its
    # 3 rad/s limit; braking it bends the torque a little more than tracking does
    peak_speed = max(float(np.max(np.abs(q[k] - q[k - 1]))) * RATE for k in range(k_reset + 1, k_reset + 1000))
    print(f"peak joint speed in the first second after the reset {peak_speed:.2f} rad/s (limit 3)")
    assert peak_speed <= 0.7 * 3.0
    assert np.all(step_after <= 2.0 * step_before + 0.5), (step_after, step_before)
    assert recovered is not None and recovered < 1000


# ---------------------------------------------------------------- (f) rehab up killed, or with SIGINT ignored
def wait_for_session(bag: Path, logs: Path, recorded_s_min: float = 0.3) -> dict[int, str]:
    """The session's node pids, once its bag holds `recorded_s_min` of the
    plant's states (it is stepping, however slowly this machine runs)."""
    wait_until(lambda: recorded_s(bag) >= recorded_s_min, timeout=120)
    pids = node_pids(logs)
    assert pids, "no node process started"
    return pids


def last_safety_is_the_hold(bag: Path) -> tuple:
    """The bag is closed and readable; its last safety status is the plant's stop in the safe hold."""
    from rosbags.highlevel import AnyReader

    from rehab_bag.typestore import rehab_typestore

    assert (bag / "metadata.yaml").is_file()
    with AnyReader([bag], default_typestore=rehab_typestore()) as r:
        counts = {c.topic: c.msgcount for c in r.connections}
    got = read_bag(bag)
    last = got["safety"][-1]
    assert counts["/joint_states"] > 100
    assert last.state == int(SafetyState.SAFE_HOLD) and "stopped" in last.reason, (last.state_name, last.reason)
    return counts["/joint_states"], last


@pytest.mark.parametrize("layout", ["composed", "distributed"])
def test_a_sigkilled_rehab_up_leaves_no_orphan_and_a_closed_bag(tmp_path, layout):
    """SIGKILL of `rehab up` itself (it can neither stop its nodes nor wait
    for the recorder): every node notices its runner's death, stops in the
    safe state, the recorder drains and closes the bag."""
    bag = tmp_path / f"orphan_{layout}"
    logs = session_logs(bag)
    p = rehab_up_zhang2011(bag, layout)
    try:
        pids = wait_for_session(bag, logs)
        p.kill()
        p.wait(timeout=10)
        end = time.monotonic() + 40
        while time.monotonic() < end and node_pids(logs):
            time.sleep(0.1)
        alive = node_pids(logs)
    finally:
        if p.poll() is None:
            p.kill()
        for pid in node_pids(logs):    # never leave one behind, even when the test fails
            os.kill(pid, signal.SIGKILL)
    assert alive == {}, alive
    states, last = last_safety_is_the_hold(bag)
    print(f"\nrehab up SIGKILLed ({layout}, {len(pids)} node process(es)): all ended, bag closed, {states} states, "
          f"last safety {last.state_name} {last.reason!r}")


def test_sigint_stops_rehab_up_started_with_sigint_ignored(tmp_path):
    """A background job of a script starts with SIGINT ignored; `rehab up`
    installs its handler anyway, so SIGINT stops it as Ctrl-C does."""
    bag = tmp_path / "sigint_ignored"
    logs = session_logs(bag)
    env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}
    p = subprocess.Popen([sys.executable, "-m", "rehab_tools.cli", "up", "zhang2011", "--duration", "60", "--bag",
                          str(bag)], cwd=ROOT, text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))  # noqa: PLW1509
    try:
        wait_for_session(bag, logs)
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
    assert "Ctrl-C" in out + err
    assert node_pids(logs) == {}
    last_safety_is_the_hold(bag)


# ---------------------------------------------------------------- (g) loopback only
def udp_sockets(pid: int) -> list[str]:
    """The local addresses (a.b.c.d:port) of every UDP socket process `pid` holds."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    found = []
    for table in ("udp", "udp6"):
        for line in Path(f"/proc/{pid}/net/{table}").read_text().splitlines()[1:]:
            fields = line.split()
            if fields[9] in inodes:
                addr, port = fields[1].split(":")
                if table == "udp":
                    ip = ".".join(str(int(addr[i:i + 2], 16)) for i in (6, 4, 2, 0))
                else:
                    ip = "ipv6:" + addr
                found.append(f"{ip}:{int(port, 16)}")
    return found


@pytest.mark.parametrize("layout", ["composed", "distributed"])
def test_a_session_holds_loopback_sockets_only(tmp_path, layout):
    """Every process of a running session: UDP sockets on 127.0.0.1 only
    (none on 0.0.0.0, none on the machine's external addresses, no
    multicast group), and the session still records."""
    bag = tmp_path / f"sockets_{layout}"
    logs = session_logs(bag)
    p = rehab_up_zhang2011(bag, layout)
    try:
        pids = wait_for_session(bag, logs)
        sockets = {re.search(r"(\w+)\.params\.yaml", cmd).group(1): udp_sockets(pid) for pid, cmd in pids.items()}
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
    total = sum(len(s) for s in sockets.values())
    wide = {name: [s for s in socks if not s.startswith("127.0.0.1:")] for name, socks in sockets.items()}
    print(f"\nsockets of a {layout} session: {len(sockets)} process(es), {total} UDP sockets; "
          f"not on loopback: {sum(len(w) for w in wide.values())} ({wide})")
    assert total >= 2 * len(sockets)
    assert all(not w for w in wide.values()), wide
    # and the session still works: the plant ran, the bag recorded its states
    last_safety_is_the_hold(bag)


# ---------------------------------------------------------------- (h) commands sent ahead, a random flood
def states_per_step(bag: Path) -> dict[int, int]:
    """Step -> how many /joint_states the bag holds for it."""
    counts: dict[int, int] = {}
    with BagStream(bag) as b:
        for _, _, m in b.decoded(["/joint_states"]):
            k = round((m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec) * 1e-9 * RATE)
            counts[k] = counts.get(k, 0) + 1
    return counts


def test_commands_sent_ahead_with_the_holders_identity_are_never_applied(tmp_path):
    """Distributed lockstep zhang2011; a process copies the holder's name and
    claim and answers every state k for steps k+1..k+8 (2 s). None is due
    when it arrives: no step is won, and every step is published exactly once."""
    bag = tmp_path / "ahead"
    _res, ahead = run_with_agent(bag, ("impersonate", "--after-step", "500", "--seconds", "2", "--offset-nm", "30"),
                                 6.0, 120, distributed=True)
    got = read_bag(bag)
    per_step = states_per_step(bag)
    steps = sorted(per_step)
    missing = steps[-1] + 1 - len(steps)
    twice = [k for k, n in per_step.items() if n > 1]
    hold = first_state(got["safety"], SafetyState.SAFE_HOLD)
    k_hold = int(hold.step) if hold is not None else steps[-1] + 1
    # A step is won when the torque applied is one of the impostor's commands for it (its commands carry
    # the holder's name: a starved impostor's late copies are recorded after the holder's answer).
    # (from the hold's step on no command is applied: its first torque is the last one applied, which
    # may equal a copy the impostor sent from the same state)
    won = [k for k, taus in got["impostor"].items() if k + 1 in got["effort"] and k < k_hold
           and any(np.allclose(got["effort"][k + 1], tau, rtol=0, atol=1e-9) for tau in taus)]
    not_holders = [k for k, (_, tau, _) in got["cmd"].items() if k + 1 in got["effort"] and k < k_hold - 1
                   and not np.allclose(got["effort"][k + 1], tau, rtol=0, atol=1e-9)]
    last = got["safety"][-1]
    print(f"\ncommands sent ahead: {ahead['sent']} over steps up to {ahead['last_step']} "
          f"({sum(map(len, got['impostor'].values()))} recorded); steps won {len(won)}, not the holder's torque "
          f"{len(not_holders)} before the safe hold at step {k_hold}; "
          f"/joint_states missing {missing}, published twice {len(twice)}; rejected_wrong_step "
          f"{last.rejected_wrong_step}; last safety {last.state_name} {last.reason!r}")
    assert ahead["sent"] > 500 and ahead["acked"]      # every one the agent sent reached the plant's reader
    assert missing == 0 and twice == []
    # a command that came in after its state (a late copy) may win one step, then the holder's
    # answer is a second one: caught, safe hold. Nothing sent ahead is ever applied.
    assert len(won) <= 1 and (not won or (hold is not None and "impersonated" in hold.reason)), (won, hold)
    assert len(not_holders) <= len(won), [(k, got["effort"][k + 1].tolist(), got["cmd"][k][1].tolist(),
                                           [t.tolist() for t in got["impostor"].get(k, [])])
                                          for k in not_holders[:3]]   # every other step before the hold: the holder's
    assert last.rejected_commands >= ahead["sent"] - len(won)      # every other one counted


@pytest.mark.parametrize("layout", ["composed", "distributed"])
def test_a_random_flood_costs_the_holder_nothing_and_is_counted_exactly(tmp_path, layout):
    """Lockstep zhang2011; a foreign process sends ~5000 commands per second
    with random step ids and claims for 3 s or until step 4500, and presses
    the e-stop 0.5 s into it: the holder answers every step in time, every
    flood command is counted, the stop (an ERROR) reaches the bag, every
    state is in it. The session outlasts the flood by far, so every command
    arrives while it runs: 20 s composed (lockstep there runs ~4x real time,
    and the starved agent once saw the plant's step ~1500 steps late: 294
    commands of a 6 s session arrived after its last status), 6 s
    distributed (~0.6x real time under the flood: the flood ends by step
    ~2500)."""
    bag = tmp_path / f"random_flood_{layout}"
    res, flood = run_with_agent(bag, ("flood-random", "--after-step", "500", "--seconds", "3", "--rate", "5000",
                                      "--estop-after", "0.5", "--until-step", "4500"),
                                6.0 if layout == "distributed" else 20.0, 180, distributed=layout == "distributed")
    got = read_bag(bag)
    per_step = states_per_step(bag)
    steps = sorted(per_step)
    last = got["safety"][-1]
    stop = first_state(got["safety"], SafetyState.ESTOP)
    won = [k for k, (_, tau, _) in got["cmd"].items()
           if k + 1 in got["effort"] and stop is not None and k < stop.step - 1
           and not np.allclose(got["effort"][k + 1], tau, rtol=0, atol=1e-9)]
    unanswered = [k for k in got["effort"] if k >= 1 and k - 1 not in got["cmd"]]
    print(f"\nrandom flood ({layout}): {flood['sent']} commands ({flood['rate']:.0f}/s, {flood['failed']} refused by "
          f"the writer); rejected_foreign {last.rejected_foreign}, rejected_commands {last.rejected_commands}; "
          f"lockstep timeouts {last.lockstep_timeouts}; steps won {len(won)}, unanswered {len(unanswered)}; "
          f"e-stop at step {stop.step if stop else None}, ERRORs in the bag {got['diag_errors']}; /joint_states "
          f"missing {steps[-1] + 1 - len(steps)}; problems {res.problems}")
    assert flood["sent"] > 3000 and flood["acked"]
    assert last.rejected_foreign == flood["sent"] == last.rejected_commands      # every one, exactly
    assert last.lockstep_timeouts == 0 and won == []
    if layout == "composed":
        # (distributed, the recorder's own /rehab/command reader takes the flood too and may lose
        # some of the controller's commands from the bag: the plant's counters above say it had them)
        assert unanswered == []
    assert stop is not None and "fault_agent" in stop.reason and got["diag_errors"] >= 1
    assert last.state == int(SafetyState.ESTOP)
    assert steps[-1] + 1 == len(steps) and all(n == 1 for n in per_step.values())


# ---------------------------------------------------------------- (i) a moving link without mass
def test_a_moving_link_without_mass_is_the_plants_own_fault(tmp_path):
    """Distributed zhang2011 with the crus's mass and inertia removed (the
    knee moves a link without mass: the dynamics cannot be integrated). The
    plant either refuses the model when it loads, or names the non-finite
    state as its own fault, in the safe state; it never publishes NaN and
    never blames the controller."""
    leg = (ROOT / "ros_ws/src/rehab_hw_sim/urdf/zhang2011_leg.urdf").read_text()
    i = leg.index('<link name="crus">')
    urdf = tmp_path / "massless_crus.urdf"
    urdf.write_text(leg[:i] + '<link name="crus"/>' + leg[leg.index("</link>", i) + len("</link>"):])
    bag = tmp_path / "massless"
    res = run_nodeset(load_nodeset("zhang2011"), duration_s=3.0, bag=bag, log=lambda m: None, distributed=True,
                      wall_timeout_s=120, overrides=[f"plant.robot={urdf}"])
    plant_log = (session_logs(bag) / "plant.log").read_text(errors="replace")
    refused = any("plant" in p and "exited early with code 2" in p for p in res.problems)
    if refused:                                  # the model refused at load: nothing ran on it
        print(f"\nmassless moving link: refused at load: {res.problems}")
        assert "mass" in plant_log
        return
    got = read_bag(bag)
    faults = [s for s in got["safety"] if s.state in (SafetyState.SAFE_HOLD, SafetyState.ESTOP)]
    print(f"\nmassless moving link: first fault {faults[0].state_name if faults else None} "
          f"{faults[0].reason[:120] if faults else ''!r}; {len(got['q'])} states, all finite "
          f"{all(np.all(np.isfinite(q)) for q in got['q'].values())}")
    assert faults and faults[0].state == int(SafetyState.ESTOP), [(s.state_name, s.reason) for s in faults[:3]]
    assert faults[0].reason.startswith("plant: non-finite state") and "not the commander's" in faults[0].reason
    assert "plant fault" in plant_log and "commander lost" not in plant_log
    assert all(np.all(np.isfinite(q)) for q in got["q"].values())
    assert all(np.all(np.isfinite(e)) for e in got["effort"].values())
