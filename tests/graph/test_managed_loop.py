"""The managed loop as `rehab up` runs it (one container, the loop manager):
the lockstep bag is byte for byte the bag the code before the manager
recorded (fixtures/<set>_lockstep_1s.json, made by bag_digest.py from the
direct-bus container); the plant is known by its role; the issue's inputs
that killed the composed process now end in a recorded state; an e-stop in
a realtime composed session is answered while it runs."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
from bag_digest import digest

from rehab_bag.reader import BagStream
from rehab_contracts.codes import SafetyState
from rehab_tools.nodeset import load_nodeset
from rehab_tools.runner import prepare, run_nodeset, session_logs

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))


@pytest.mark.parametrize("nodeset", ["zhang2011", "pan2013"])
def test_managed_lockstep_bag_is_the_bag_of_the_code_before(tmp_path, nodeset):
    fixture = json.loads((HERE / "fixtures" / f"{nodeset}_lockstep_1s.json").read_text())
    ns = load_nodeset(nodeset)
    assert ns.processes, "the set composes its loop (one container: the loop manager)"
    res = run_nodeset(ns, duration_s=fixture["duration_s"], bag=tmp_path / "bag", log=lambda m: None,
                      wall_timeout_s=180)
    assert res.ok, res.problems
    assert len(res.nodes) == 1
    log = (res.logs / "loop.log").read_text()
    assert "loop manager: periods 1001" in log       # the manager ran the periods
    got = digest(res.bag)
    for topic, want in fixture["topics"].items():
        assert got.get(topic) == want, topic
    for topic in fixture.get("excluded", {}):
        assert got[topic]["count"] == 1001, topic      # every step's, once


def test_the_plant_is_known_by_its_role_not_its_package():
    """A driver node in a package of its own, named by its role: it gets the
    session's mode and duration, and no sim time (it owns /clock)."""
    ns = load_nodeset("zhang2011")
    plant = ns.node("plant")
    plant.package, plant.executable, plant.declared_role = "my_robot_driver", "arm", "hardware"
    prepare(ns, duration_s=2.0, mode="realtime", bag=None, overrides=None)
    assert plant.parameters["mode"] == "realtime" and plant.parameters["duration_s"] == 2.0
    assert "use_sim_time" not in plant.parameters
    assert ns.node("controller").parameters["use_sim_time"] is True
    bad = load_nodeset("zhang2011")
    bad.node("plant").declared_role = "controller"
    with pytest.raises(ValueError, match="no node with the role 'hardware'"):
        prepare(bad, duration_s=1.0, mode="lockstep", bag=None, overrides=None)


def _safety(bag: Path) -> list:
    with BagStream(bag) as b:
        return [m for _, _, m in b.decoded(["/rehab/safety"])]


def _diagnostics(bag: Path) -> list[str]:
    with BagStream(bag) as b:
        return [f"{s.name}: {s.message}" for _, _, m in b.decoded(["/diagnostics"]) for s in m.status]


def test_a_mode_that_breaks_the_law_ends_recorded_never_in_the_process_s_death(tmp_path):
    """The issue's input: slotine_li_rbf with sl_rbf_count = inf (an
    OverflowError in the callback killed the composed process). Rejected or
    contained, the session runs to its end and the bag says what happened."""
    import subprocess

    from test_faults import DOMAIN_LINE

    from rehab_tools.isolation import isolated_env

    agent: dict = {}

    def log(line: str) -> None:
        m = DOMAIN_LINE.search(line)
        if m and "proc" not in agent:
            domain = int(m.group(1))
            code = ("import rclpy, time\n"
                    "from rehab_msgs.msg import ControlMode\n"
                    "from rehab_contracts.qos import LATCHED_QOS\n"
                    "rclpy.init(); n = rclpy.create_node('mode_tester')\n"
                    "p = n.create_publisher(ControlMode, '/rehab/mode', LATCHED_QOS)\n"
                    "p.publish(ControlMode(law='slotine_li_rbf', parameter_names=['sl_rbf_count'], "
                    "parameter_values=[float('inf')]))\n"
                    "end = time.monotonic() + 30\n"
                    "while time.monotonic() < end: rclpy.spin_once(n, timeout_sec=0.1)\n")
            agent["proc"] = subprocess.Popen([sys.executable, "-c", code], env=isolated_env(domain))

    try:
        res = run_nodeset(load_nodeset("zhang2011"), duration_s=2.0, bag=tmp_path / "bag", log=log,
                          wall_timeout_s=180)
    finally:
        if "proc" in agent:
            agent["proc"].kill()
            agent["proc"].wait()
    assert all(n.returncode == 0 for n in res.nodes), [(n.name, n.returncode) for n in res.nodes]
    with BagStream(tmp_path / "bag") as b:
        states = sum(1 for _ in b.decoded(["/joint_states"]))
    assert states == 2001                               # the loop went on to the session's end
    safety, diags = _safety(tmp_path / "bag"), _diagnostics(tmp_path / "bag")
    contained = [s for s in safety if s.state == SafetyState.SAFE_HOLD and "controller" in s.reason]
    rejected = [d for d in diags if "rejected mode" in d]
    assert contained or rejected, (safety[-3:], diags[-5:])


def test_estop_in_a_realtime_composed_session_is_answered_while_it_runs(tmp_path):
    """main's composed realtime loop answered an e-stop at step 3000 only
    after the 15 s session had ended; the managed loop serves it from the
    executor's own thread, between two periods."""
    sys.path.insert(0, str(HERE))
    from test_faults import first_state, run_with_agent

    res, stop = run_with_agent(tmp_path / "bag", ("estop", "--after-step", "1500", "--hold", "0.5"), 6.0, 180,
                               mode="realtime")
    safety = _safety(tmp_path / "bag")
    estop = first_state(safety, SafetyState.ESTOP)
    assert estop is not None, "the e-stop never reached the plant"
    assert estop.step < 6000 - 1000                      # answered with at least a second of session left
    assert estop.step >= stop["stop_step"]
    print(f"\nrealtime composed e-stop: requested at step {stop['stop_step']}, plant in ESTOP at step "
          f"{estop.step}, answered in {stop['stop_rtt_ms']:.1f} ms (smoke figure, loaded machine)")
    assert res.nodes and res.nodes[0].returncode == 0


def test_a_killed_loop_process_is_reported_and_its_bag_recovered_saying_so(tmp_path):
    """SIGKILL the composed loop (plant, controller, interpolator, recorder
    in one process): `rehab up` says so, recovers the bag, and the bag's
    last word is the crash (an ERROR on /diagnostics)."""
    import os
    import signal
    import threading

    from test_faults import node_pids, recorded_s, wait_until

    from rehab_bag.recover import CRASH_NAME

    bag = tmp_path / "crash"
    logs = session_logs(bag)
    killed: dict = {}

    def killer() -> None:
        if wait_until(lambda: bool(node_pids(logs)) and recorded_s(bag) >= 1.0, timeout=90):
            pid = next(iter(node_pids(logs)))
            os.kill(pid, signal.SIGKILL)
            killed["pid"] = pid

    t = threading.Thread(target=killer, daemon=True)
    t.start()
    res = run_nodeset(load_nodeset("zhang2011"), duration_s=60.0, bag=bag, log=lambda m: None, wall_timeout_s=120)
    t.join(timeout=5)
    assert "pid" in killed
    assert any("died with code -9 (SIGKILL)" in p and "ended in a crash" in p for p in res.problems), res.problems
    with BagStream(bag) as b:
        diags = [(s.name, s.level, s.message) for _, _, m in b.decoded(["/diagnostics"]) for s in m.status]
        states = sum(1 for _ in b.decoded(["/joint_states"]))
    assert diags[-1][0] == CRASH_NAME and diags[-1][1] == 2
    assert states >= 1000


def test_a_stall_of_the_loop_process_is_on_diagnostics_and_in_the_bag(tmp_path):
    """SIGSTOP the realtime composed loop for 300 ms: the periods it missed
    are skipped (not bunched), counted, and reported on /diagnostics at once,
    so the bag says so (main's loop left no trace of it)."""
    import os
    import signal
    import threading
    import time

    from test_faults import node_pids, recorded_s, wait_until

    bag = tmp_path / "stall"
    logs = session_logs(bag)
    stalled: dict = {}

    def staller() -> None:
        if wait_until(lambda: bool(node_pids(logs)) and recorded_s(bag) >= 1.0, timeout=90):
            pid = next(iter(node_pids(logs)))
            os.kill(pid, signal.SIGSTOP)
            time.sleep(0.3)            # the stall itself (not a wait for something)
            os.kill(pid, signal.SIGCONT)
            stalled["pid"] = pid

    t = threading.Thread(target=staller, daemon=True)
    t.start()
    res = run_nodeset(load_nodeset("zhang2011"), duration_s=4.0, mode="realtime", bag=bag, log=lambda m: None,
                      wall_timeout_s=120)
    t.join(timeout=5)
    assert "pid" in stalled
    assert res.nodes and res.nodes[0].returncode == 0
    with BagStream(bag) as b:
        reports = [{kv.key: kv.value for kv in s.values} for _, _, m in b.decoded(["/diagnostics"])
                   for s in m.status if s.name.endswith("loop manager")]
    assert reports, "no loop manager report in the bag"
    assert max(int(r.get("skipped", 0)) for r in reports) >= 250
