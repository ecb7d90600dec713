"""`rehab up --robot`'s graph on the Panda (7 revolute joints, a prismatic
finger and its mimic, fixed hand joints): the recorded bag's /tf and
/tf_static, read back, give the forward kinematics of the recorded joint
states; the session tracks, records and analyses without a node set."""
from __future__ import annotations

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from urdf_robots import robot_uri

from rehab_analysis.bag_analysis import analyze_bag
from rehab_bag.typestore import rehab_typestore
from rehab_hw_sim.core.robot_state import Transform, compose
from rehab_tools.robot_nodeset import robot_nodeset
from rehab_tools.runner import run_nodeset

DURATION = 2.0


def _read(bag, topic):
    with AnyReader([bag], default_typestore=rehab_typestore()) as r:
        conns = [c for c in r.connections if c.topic == topic]
        return [r.deserialize(raw, c.msgtype) for c, _, raw in r.messages(connections=conns)]


def _transforms(msg) -> list[Transform]:
    return [Transform(t.header.frame_id, t.child_frame_id,
                      (t.transform.translation.x, t.transform.translation.y, t.transform.translation.z),
                      (t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z,
                       t.transform.rotation.w)) for t in msg.transforms]


@pytest.fixture(scope="module")
def panda_session(tmp_path_factory):
    ns, plan = robot_nodeset(robot_uri("panda"))
    bag = tmp_path_factory.mktemp("panda") / "bag"
    res = run_nodeset(ns, duration_s=DURATION, bag=bag, log=lambda m: None, wall_timeout_s=300)
    return res, plan


def test_the_session_runs_records_and_tracks(panda_session):
    res, plan = panda_session
    assert res.ok, res.problems
    summary = analyze_bag(res.bag, after_s=1.0)
    assert summary["faults"] == 0
    assert summary["topics"]["/joint_states"] == int(DURATION * 1000) + 1
    assert summary["topics"]["/tf"] == int(DURATION * 20) + 1            # 20 Hz of stamp time, from step 0
    assert summary["topics"]["/tf_static"] == 1
    assert max(v["mae_rad"] for v in summary["per_joint"].values()) < 0.002


def test_the_recorded_tf_is_the_forward_kinematics_of_the_recorded_states(panda_session):
    res, plan = panda_session
    m = plan.model
    static = _transforms(_read(res.bag, "/tf_static")[0])
    states = {(s.header.stamp.sec, s.header.stamp.nanosec): s for s in _read(res.bag, "/joint_states")}
    tfs = _read(res.bag, "/tf")
    assert len(tfs) > 10
    checked = 0
    for msg in tfs:
        stamp = (msg.transforms[0].header.stamp.sec, msg.transforms[0].header.stamp.nanosec)
        state = states[stamp]
        q = np.array([state.position[list(state.name).index(n)] for n in m.joint_names])
        pose = compose(_transforms(msg) + static, "panda_link0", "panda_hand_tcp")
        assert pose[:3, 3] == pytest.approx(m.frame_position(q, "panda_hand_tcp"), abs=1e-9)
        # the followed finger: both fingers mirror each other about the hand
        left = compose(_transforms(msg) + static, "panda_hand", "panda_leftfinger")
        right = compose(_transforms(msg) + static, "panda_hand", "panda_rightfinger")
        assert left[1, 3] == pytest.approx(-right[1, 3], abs=1e-12) and left[1, 3] == pytest.approx(q[7])
        checked += 1
    assert checked == len(tfs)


def test_rehab_up_robot_is_one_command(tmp_path):
    """What a new user types: `rehab up --robot URDF` - tracked, recorded (with /tf), analysed."""
    import json
    import os
    import subprocess
    import sys

    from urdf_robots import robot_path

    env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}   # it leases a free domain
    bag = tmp_path / "twodofs"
    out = subprocess.run([sys.executable, "-m", "rehab_tools.cli", "up", "--robot", str(robot_path("twodofs")),
                          "--duration", "1.5", "--after", "1", "--bag", str(bag), "--json"],
                         capture_output=True, text=True, timeout=600, env=env)
    assert out.returncode == 0, out.stderr[-2000:]
    res = json.loads(out.stdout)
    assert res["ok"] and res["problems"] == []
    a = res["analysis"]
    assert a["faults"] == 0 and a["joints"] == ["J1", "J2"]
    assert a["topics"]["/tf"] == 31 and a["topics"]["/tf_static"] == 1
    assert max(v["mae_rad"] for v in a["per_joint"].values()) < 0.002
    assert "start pose: 0 rad, 0 rad" in out.stderr and "gains (computed_torque)" in out.stderr
