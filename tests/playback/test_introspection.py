"""rehab topic list|info|echo|hz and rehab param list|get|set|describe on a live
graph: the player (its own process, looping the sample bag) looked at through
rclpy's graph API and its parameter services; and the rate meter.

The commands run in this process on one shared GraphClient (a DDS participant
that comes back in the same process is discovered only seconds later), and
once end to end as the rehab executable in a process of its own."""
from __future__ import annotations

import json
import subprocess

import pytest

from rehab_tools import cli
from rehab_tools.rates import RateMeter

from .helpers import domain, env_for, executable, rehab, stop


@pytest.fixture(scope="module")
def live(sample):
    env = env_for(domain(30))
    proc = subprocess.Popen([str(executable("player")), "--ros-args", "-p", f"bag_path:={sample}",
                             "-p", "loop:=true"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        yield env
    finally:
        stop(proc)


@pytest.fixture(scope="module")
def graph(live):
    import os

    from rehab_tools.introspection import GraphClient

    saved = os.environ.get("ROS_DOMAIN_ID")
    os.environ["ROS_DOMAIN_ID"] = live["ROS_DOMAIN_ID"]
    try:
        g = GraphClient()
    finally:
        if saved is None:
            os.environ.pop("ROS_DOMAIN_ID", None)
        else:
            os.environ["ROS_DOMAIN_ID"] = saved
    try:
        yield g
    finally:
        g.close()


@pytest.fixture
def run(graph, capfd):
    def call(*argv: str) -> tuple[int, str, str]:
        args = cli.build_parser().parse_args(list(argv))
        code = args.func(args, graph)
        out, err = capfd.readouterr()
        return code, out, err

    return call


def test_topic_echo_list_info_hz(run):
    # readiness: wait for the player's /joint_states
    code, out, err = run("topic", "echo", "/joint_states", "--json", "-n", "3", "--timeout", "30")
    assert code == 0, err
    msgs = [json.loads(line) for line in out.splitlines()]
    assert len(msgs) == 3 and msgs[0]["name"] == ["hip_flexion", "knee_flexion"]
    assert len(msgs[0]["position"]) == 2

    code, out, _ = run("topic", "list", "-v")
    assert code == 0
    assert "/joint_states [sensor_msgs/msg/JointState]  1 publisher(s)" in out
    assert "/rehab/command [rehab_msgs/msg/EffortCommand]" in out
    assert "_rehab_cli" not in out

    code, out, _ = run("topic", "info", "/robot_description")
    assert code == 0 and "Publisher count: 1" in out and "/player: reliable, transient_local" in out

    code, out, _ = run("topic", "echo", "/robot_description", "--once", "--field", "data")
    assert code == 0 and "zhang2011" in out  # latched: the URDF, long after it was played

    code, out, _ = run("topic", "hz", "/joint_states", "--duration", "1.5", "--json")
    rep = json.loads(out)
    assert code == 0 and rep["messages"] > 10 and rep["rate_hz"] > 0

    code, _, err = run("topic", "echo", "/no/such/topic", "--once", "--timeout", "0.5")
    assert code == 2 and "no publisher of /no/such/topic" in err


def test_param_list_get_set_describe(run):
    code, out, err = run("param", "list", "/player")
    assert code == 0, err
    names = [line.strip() for line in out.splitlines()[1:]]
    assert {"bag_path", "rate", "loop", "paused", "topics", "clock_hz"} <= set(names)

    code, out, _ = run("param", "get", "player", "rate", "loop")
    assert code == 0 and "rate: 1.0 (double)" in out and "loop: true (bool)" in out

    code, out, _ = run("param", "set", "player", "rate", "2")  # an integer for a double: taken as 2.0
    assert code == 0 and "successful" in out
    code, out, _ = run("param", "get", "player", "rate", "--json")
    assert json.loads(out) == {"rate": 2.0}

    code, _, err = run("param", "set", "player", "rate", "500")
    assert code == 1 and "above its maximum" in err
    code, _, err = run("param", "set", "player", "bag_path", "elsewhere")
    assert code == 1 and "read-only" in err
    code, out, _ = run("param", "get", "player", "no_such_parameter")
    assert code == 1 and "not set" in out

    code, out, _ = run("param", "describe", "player", "rate")
    assert code == 0 and "playback speed" in out and "read only: false" in out

    code, out, _ = run("param", "list")
    assert code == 0 and "/player:" in out
    code, _, err = run("param", "get", "no_such_node", "x")
    assert code == 2 and "node /no_such_node not found" in err


def test_the_rehab_executable_end_to_end(live, run):
    assert run("topic", "echo", "/rehab/command", "--once", "--timeout", "30")[0] == 0  # the player is up
    r = rehab("topic", "--discovery", "20", "list", "-t", env=live, timeout=60)
    assert r.returncode == 0 and "/rehab/reference [rehab_msgs/msg/Reference]" in r.stdout, r.stderr
    r = rehab("param", "--discovery", "20", "get", "/player", "loop", env=live, timeout=60)
    assert r.returncode == 0 and "loop: true (bool)" in r.stdout, r.stderr


def test_rate_meter():
    m = RateMeter(window=4)
    assert m.report() is None
    for t in (0.0, 0.01, 0.02, 0.03, 0.05, 0.07):
        m.add(t)
    rep = m.report()
    assert rep.window == 5 and rep.messages == 6
    assert rep.rate_hz == pytest.approx(1 / 0.015)
    assert rep.min_s == pytest.approx(0.01) and rep.max_s == pytest.approx(0.02)
