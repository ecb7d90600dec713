"""Multi-process tests: the installed executables brought up as a node set,
exactly as `rehab up` runs them; every process is cleaned up by the runner
(SIGINT, wait, kill), also when an assertion fails afterwards."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from rehab_analysis.bag_analysis import analyze_bag
from rehab_bag.typestore import rehab_typestore
from rehab_tools.nodeset import NodeSetError, list_nodesets, load_nodeset
from rehab_tools.runner import run_nodeset

ROOT = Path(__file__).resolve().parents[2]
DURATION = 1.0


def _domain(offset: int) -> int:
    return 1 + (os.getpid() + offset) % 100


def _payloads(bag: Path, topic: str) -> list[bytes]:
    with AnyReader([bag], default_typestore=rehab_typestore()) as r:
        conns = [c for c in r.connections if c.topic == topic]
        return [raw for _, _, raw in r.messages(connections=conns)]


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    """The default node set run twice, 1 s of simulated time each."""
    base = tmp_path_factory.mktemp("runs")
    results = []
    for i in range(2):
        bag = base / f"run{i}"
        res = run_nodeset(load_nodeset("zhang2011"), duration_s=DURATION, bag=bag, log=lambda m: None,
                          wall_timeout_s=120)
        results.append(res)
    return results


def test_default_nodeset_is_listed():
    assert "zhang2011" in list_nodesets()


def test_session_runs_clean_and_records_every_step(two_runs):
    res = two_runs[0]
    assert res.ok, res.problems
    assert res.nodes, "the runner started no node"
    assert all(n.returncode == 0 for n in res.nodes), [(n.name, n.returncode) for n in res.nodes]
    summary = analyze_bag(res.bag, after_s=0.5)
    steps = int(DURATION * 1000) + 1
    assert summary["topics"]["/joint_states"] == steps
    assert summary["topics"]["/rehab/command"] == steps
    assert summary["topics"]["/rehab/reference"] >= steps
    assert summary["samples"] == steps
    assert summary["faults"] == 0
    # Computed torque PD on the 20 %-off model: bounded tracking (the RBF term
    # of zhang2011 is what brings it under 5 mrad; without it ~0.25 rad).
    for j in summary["joints"]:
        assert summary["per_joint"][j]["mae_rad"] < 0.5


def test_lockstep_is_deterministic(two_runs):
    a, b = (_payloads(r.bag, "/joint_states") for r in two_runs)
    assert len(a) == len(b) == int(DURATION * 1000) + 1
    assert a == b
    ca, cb = (_payloads(r.bag, "/rehab/command") for r in two_runs)
    assert ca == cb


def test_unknown_override_is_refused_before_anything_starts():
    ns = load_nodeset("zhang2011")
    with pytest.raises(NodeSetError, match="no node"):
        ns.apply_overrides(["no_such_parameter=1"])
    with pytest.raises(NodeSetError, match="maximum"):
        load_nodeset("zhang2011").apply_overrides(["patient_share=3"])
    with pytest.raises(NodeSetError, match="has no parameter"):
        load_nodeset("zhang2011").apply_overrides(["plant.kp=[1]"])
    ns = load_nodeset("zhang2011")
    ns.apply_overrides(["kp=[20, 30]", "plant.seed=7"])
    assert ns.node("controller").parameters["kp"] == [20.0, 30.0]
    assert ns.node("plant").parameters["seed"] == 7


def _rehab(*args: str, timeout: float = 180) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}  # rehab up leases a free one
    return subprocess.run([sys.executable, "-m", "rehab_tools.cli", *args], capture_output=True, text=True,
                          timeout=timeout, env=env, cwd=ROOT)


def _level(level) -> int:
    return level[0] if isinstance(level, (bytes, bytearray)) else int(level)


def _indices_from_bag(bag: Path, after_s: float) -> dict:
    """The tracking and torque indices computed here from the bag alone (rosbags, not rehab_bag or
    rehab_analysis): /joint_states and /rehab/reference paired on equal header stamps, e = q - qd by
    joint name, t from the first pair; the applied torque of a state is the effort of the next state
    (the plant publishes what it applied over a step in the state after it)."""
    states: dict[int, tuple[dict[str, float], dict[str, float]]] = {}
    refs: dict[int, dict[str, float]] = {}
    names: list[str] = []
    with AnyReader([bag], default_typestore=rehab_typestore()) as r:
        conns = [c for c in r.connections if c.topic in ("/joint_states", "/rehab/reference")]
        for c, _, raw in r.messages(connections=conns):
            m = r.deserialize(raw, c.msgtype)
            ns = int(m.header.stamp.sec) * 1_000_000_000 + int(m.header.stamp.nanosec)
            if c.topic == "/joint_states":
                names = names or list(m.name)
                states[ns] = (dict(zip(m.name, m.position, strict=True)), dict(zip(m.name, m.effort, strict=True)))
            else:
                refs[ns] = dict(zip(m.name, m.position, strict=True))
    stamps = sorted(states)
    following = dict(zip(stamps, stamps[1:], strict=False))
    paired = [ns for ns in stamps if ns in refs]
    e = np.array([[states[ns][0][j] - refs[ns][j] for j in names] for ns in paired])
    tau = np.array([[states[following[ns]][1][j] if ns in following else np.nan for j in names] for ns in paired])
    t = (np.array(paired, dtype=np.int64) - paired[0]) * 1e-9
    per_joint = {}
    for k, j in enumerate(names):
        a = np.abs(e[:, k])
        per_joint[j] = {"mae_rad": a.max(), "sae_rad": a.sum(), "rms_rad": np.sqrt(np.mean(e[:, k] ** 2)),
                        "mae_after_rad": a[t >= after_s].max(), "mat_nm": np.nanmax(np.abs(tau[:, k]))}
    return {"joints": names, "samples": len(paired), "duration_s": t[-1], "t0_s": paired[0] * 1e-9,
            "states": len(states), "per_joint": per_joint}


def test_cli_up_json_and_analyze(tmp_path):
    from rehab_analysis.bag_analysis import TORQUE_SOURCE

    bag = tmp_path / "cli_run"
    after = 0.25
    r = _rehab("up", "zhang2011", "--duration", "0.5", "--bag", str(bag), "--set", "plant.seed=3", "--json",
               "--after", str(after))
    assert r.returncode == 0, r.stdout + r.stderr
    out = json.loads(r.stdout)
    assert out["ok"] and out["problems"] == [] and out["bag"] == str(bag)
    want = _indices_from_bag(bag, after)
    assert want["samples"] == 501   # 0.5 s at 1 kHz, both ends
    a = _rehab("analyze", str(bag), "--json", "--after", str(after))
    assert a.returncode == 0, a.stderr
    result = json.loads(a.stdout)  # nothing but one JSON object on stdout
    for got in (out["analysis"], result):
        assert got["joints"] == want["joints"] and got["samples"] == want["samples"]
        assert got["topics"]["/joint_states"] == want["states"]
        assert got["torque_source"] == TORQUE_SOURCE["applied"]
        assert np.isclose(got["duration_s"], want["duration_s"], rtol=0, atol=1e-9)
        assert np.isclose(got["t0_s"], want["t0_s"], rtol=0, atol=1e-9)
        for j in want["joints"]:
            for key, value in want["per_joint"][j].items():
                assert np.isclose(got["per_joint"][j][key], value, rtol=1e-9, atol=1e-12), (j, key)
    text = _rehab("analyze", str(bag), "--after", str(after))
    assert text.returncode == 0
    for j in want["joints"]:
        line = next(x for x in text.stdout.splitlines() if x.startswith(j + " "))
        assert f"{want['per_joint'][j]['mae_rad']:.5f}" in line and f"{want['per_joint'][j]['mat_nm']:.3f}" in line


def _error_statuses(bag: Path) -> list[tuple[str, str]]:
    """(name, message) of every /diagnostics status at level ERROR in the bag, in log order (rosbags)."""
    out = []
    with AnyReader([bag], default_typestore=rehab_typestore()) as r:
        conns = [c for c in r.connections if c.topic == "/diagnostics"]
        for c, _, raw in r.messages(connections=conns):
            out.extend((s.name, s.message) for s in r.deserialize(raw, c.msgtype).status if _level(s.level) == 2)
    return out


def test_cli_up_fails_when_a_node_reports_a_fault(tmp_path):
    # Gains of the wrong length: the controller refuses its law (an ERROR on
    # /diagnostics) and does not claim the plant; the plant starts without a
    # commander after start_timeout_s, holds the leg on its own (safe hold),
    # and `rehab up` fails, naming each fault as the bag recorded it.
    bag = tmp_path / "bad"
    r = _rehab("up", "zhang2011", "--duration", "0.3", "--bag", str(bag),
               "--set", "controller.kp=[1, 2, 3]", "--set", "plant.start_timeout_s=2")
    assert r.returncode == 1, r.stdout + r.stderr
    errors = _error_statuses(bag)
    controller = [(n, m) for n, m in errors if n.startswith("controller:")]
    assert controller and any("kp" in m for _, m in controller), errors   # the refused gain is named
    assert f"problem: {len(errors)} fault(s) reported on /diagnostics (level ERROR)" in r.stdout, r.stdout
    last = dict(errors)   # each status name with its last message
    for name, message in last.items():
        assert f"problem: fault: {name}: {message}" in r.stdout, (name, message, r.stdout)
    assert r.stdout.rstrip().endswith("[rehab up] FAILED")


def test_cli_errors_are_clear(tmp_path):
    r = _rehab("up", "no_such_set")
    assert r.returncode == 2 and "unknown node set" in r.stderr
    r = _rehab("analyze", str(tmp_path))
    assert r.returncode == 2 and "Traceback" not in r.stderr
    r = _rehab("up", "zhang2011", "--set", "bogus=1")
    assert r.returncode == 2 and "bogus" in r.stderr


def test_reference_and_state_align_on_the_circle(two_runs):
    """The recorded reference is the zhang2011 circle through IK."""
    from rehab_control.core.circle_trajectory import FootCircle

    with AnyReader([two_runs[0].bag], default_typestore=rehab_typestore()) as r:
        conns = [c for c in r.connections if c.topic == "/rehab/reference"]
        refs = [r.deserialize(raw, c.msgtype) for c, _, raw in r.messages(connections=conns)]
    circle = FootCircle()
    assert len(refs) > 1000
    for msg in refs[::97]:
        q, _, _ = circle.sample(msg.step * 1e-3)
        assert np.allclose(msg.position, q, atol=1e-12)


def test_cli_up_fails_when_a_node_dies(tmp_path):
    # A start position outside the joint limits: the plant refuses to start
    # (exit code 2) and the runner reports it and stops the others.
    r = _rehab("up", "zhang2011", "--duration", "0.3", "--bag", str(tmp_path / "dead"),
               "--set", "plant.initial_positions=[5.0, 5.0]")
    assert r.returncode != 0
    assert "exited early with code 2" in r.stdout and "node 'plant'" in r.stdout, r.stdout


def test_recorder_closes_the_bag_cleanly_on_sigterm(tmp_path):
    """The recorder executable, alone, stopped by SIGTERM: the bag is valid
    and its metadata counts match the MCAP file."""
    import signal
    import time

    import yaml
    from mcap.reader import make_reader

    from rehab_tools.nodeset import NodeSpec

    exe = NodeSpec("recorder", "rehab_bag", "recorder").executable_path()
    bag = tmp_path / "term"
    env = dict(os.environ, ROS_DOMAIN_ID=str(_domain(70)))
    p = subprocess.Popen([str(exe), "--ros-args", "-p", f"bag_path:={bag}"], env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.monotonic() + 30
        while not (bag / "metadata.yaml").exists() and not any(bag.glob("*.mcap")) and time.monotonic() < deadline:
            time.sleep(0.1)
        # the bag's file exists once the node is built; its stop signals are handled from before that
        p.send_signal(signal.SIGTERM)
        out, _ = p.communicate(timeout=30)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 0, out
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    with open(next(bag.glob("*.mcap")), "rb") as f:
        summary = make_reader(f).get_summary()
    assert meta["message_count"] == summary.statistics.message_count


@pytest.mark.parametrize("nodeset, overrides", [
    ("zhang2011", ["law=computed_torque_rbf", "plant.seed=11"]),
    ("pehlivan2013", ["plant.payload_kg=2.0"]),
])
def test_inprocess_run_agrees_with_the_graph(tmp_path, nodeset, overrides):
    """The same node set run through the graph (recorded) and in-process
    gives the same states, references and torques to 1e-9."""
    from rehab_bag.reader import load_session
    from rehab_tools.inprocess import run_inprocess

    res = run_nodeset(load_nodeset(nodeset), duration_s=DURATION, bag=tmp_path / "g", overrides=list(overrides),
                      log=lambda m: None, wall_timeout_s=120)
    assert res.ok, res.problems
    s = load_session(tmp_path / "g")
    run = run_inprocess(load_nodeset(nodeset), DURATION, overrides)
    assert s.q.shape == run.q.shape
    assert np.max(np.abs(s.q - run.q)) <= 1e-9
    qd = s.qd[np.isin(s.ref_ns, s.state_ns)]
    tau = s.tau[np.isin(s.cmd_ns, s.state_ns)]
    assert np.max(np.abs(qd - run.qd)) <= 1e-9
    assert np.max(np.abs(tau - run.tau)) <= 1e-9
    # and the run is not trivially still: the limb moved along its reference
    assert np.ptp(run.q[:, 0]) > 0.05


def _all_payloads(bag: Path) -> dict[str, list[bytes]]:
    from rehab_bag.reader import BagStream

    out: dict[str, list[bytes]] = {}
    with BagStream(bag) as r:
        for topic, _, raw in r.messages():
            out.setdefault(topic, []).append(bytes(raw))
    return out


def test_composed_and_distributed_lockstep_give_the_same_bag(tmp_path, two_runs):
    """The default set composed (one container, direct loop, recorder inside)
    and distributed (one process per node) record byte-identical payloads on
    every topic but /diagnostics (the plant's report holds wall-clock times)."""
    ns = load_nodeset("zhang2011")
    assert ns.processes, "the default set composes its loop"
    res = run_nodeset(load_nodeset("zhang2011"), duration_s=DURATION, bag=tmp_path / "dist", log=lambda m: None,
                      wall_timeout_s=120, distributed=True)
    assert res.ok, res.problems
    assert len(res.nodes) == len(ns.nodes)           # one process per node
    assert len(two_runs[0].nodes) < len(ns.nodes)    # the composed runs had fewer
    composed, distributed = _all_payloads(two_runs[0].bag), _all_payloads(res.bag)
    assert set(composed) == set(distributed)
    for topic in sorted(composed):
        if topic == "/diagnostics":
            continue
        assert composed[topic] == distributed[topic], topic
    assert len(composed["/joint_states"]) == int(DURATION * 1000) + 1
