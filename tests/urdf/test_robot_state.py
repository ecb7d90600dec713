"""/tf from forward kinematics: the transforms of every URDF joint (core), and
the broadcaster node (launch-free)."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from ros_harness import params

from rehab_contracts.robot_model import RobotModel
from rehab_hw_sim.core.robot_state import RobotStateTransforms, compose


@pytest.mark.parametrize("robot, root, tip", [("panda", "panda_link0", "panda_hand_tcp"),
                                              ("ur5", "world", "ee_link"), ("twodofs", "world", "Tip"),
                                              ("double_pendulum_continuous", "base_link", "link2")])
def test_the_chained_transforms_are_the_forward_kinematics(urdf_text, robot, root, tip):
    m = RobotModel.from_urdf_string(urdf_text(robot))
    tf = RobotStateTransforms(m)
    rng = np.random.default_rng(1)
    lo = np.where(np.isfinite(m.lower), m.lower, -7.0)
    hi = np.where(np.isfinite(m.upper), m.upper, 7.0)
    static = tf.static()
    for _ in range(5):
        q = rng.uniform(lo, hi)
        pose = compose(tf.moving(q) + static, root, tip)
        pin.framesForwardKinematics(m.model, m.data, m.configuration(q))
        expected = m.data.oMf[m.frame_id(root)].actInv(m.data.oMf[m.frame_id(tip)])
        assert pose[:3, 3] == pytest.approx(expected.translation, abs=1e-12)
        assert pose[:3, :3] == pytest.approx(expected.rotation, abs=1e-12)
        if root == "world":
            assert pose[:3, 3] == pytest.approx(m.frame_position(q, tip), abs=1e-12)


def test_moving_joints_go_to_tf_and_fixed_ones_to_tf_static(urdf_text):
    tf = RobotStateTransforms(RobotModel.from_urdf_string(urdf_text("panda")))
    assert tf.moving_joints == [f"panda_joint{i}" for i in range(1, 8)] + ["panda_finger_joint1",
                                                                          "panda_finger_joint2"]
    assert set(tf.fixed_joints) == {"panda_joint8", "panda_hand_joint", "panda_hand_tcp_joint"}
    moving = tf.moving(np.zeros(8))
    assert [(t.parent, t.child) for t in moving][:2] == [("panda_link0", "panda_link1"), ("panda_link1", "panda_link2")]
    for t in moving + tf.static():
        assert np.linalg.norm(t.rotation) == pytest.approx(1.0)


def test_the_broadcaster_publishes_tf_from_joint_states(harness, urdf_text):
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String
    from tf2_msgs.msg import TFMessage

    from rehab_contracts.qos import LATCHED_QOS, LOOP_QOS
    from rehab_contracts.stamps import ns_to_stamp
    from rehab_hw_sim.robot_state_broadcaster_node import RobotStateBroadcasterNode

    xml = urdf_text("panda")
    m = RobotModel.from_urdf_string(xml)
    node = harness.add(RobotStateBroadcasterNode(parameter_overrides=params(publish_rate_hz=100.0)))
    probe = harness.helper("tf_probe")
    got, static = [], []
    probe.create_subscription(TFMessage, "/tf", got.append, LOOP_QOS)
    probe.create_subscription(TFMessage, "/tf_static", static.append, LATCHED_QOS)
    states = probe.create_publisher(JointState, "/joint_states", LOOP_QOS)
    desc = probe.create_publisher(String, "/robot_description", LATCHED_QOS)
    assert harness.spin_until(lambda: states.get_subscription_count() >= 1, 10.0)
    q = (m.lower + m.upper) / 2
    # states before the description are kept and answered once it comes
    for k in range(0, 30):   # 1 kHz stamps: at 100 Hz only k = 0, 10, 20 are published
        states.publish(JointState(name=m.joint_names, position=list(q + 1e-3 * k), header=_header(ns_to_stamp(k * 1_000_000))))
    harness.spin_for(0.2)
    assert got == []
    desc.publish(String(data=xml))
    assert harness.spin_until(lambda: len(got) >= 3 and static, 10.0), (len(got), len(static))
    assert [t.transforms[0].header.stamp.nanosec for t in got[:3]] == [0, 10_000_000, 20_000_000]
    tf = {t.child_frame_id: t for t in got[2].transforms}
    assert tf["panda_link1"].header.frame_id == "panda_link0"
    ref = RobotStateTransforms(m).moving(q + 0.02)
    r = tf["panda_link4"].transform
    want = next(t for t in ref if t.child == "panda_link4")
    assert (r.translation.x, r.translation.y, r.translation.z) == pytest.approx(want.translation, abs=1e-12)
    assert {t.child_frame_id for t in static[0].transforms} == {"panda_link8", "panda_hand", "panda_hand_tcp"}
    # names in another order are matched by name; wrong names are rejected, the node goes on
    states.publish(JointState(name=list(reversed(m.joint_names)), position=list(reversed(q.tolist())),
                              header=_header(ns_to_stamp(40_000_000))))
    states.publish(JointState(name=["nope"], position=[0.0], header=_header(ns_to_stamp(60_000_000))))
    states.publish(JointState(name=m.joint_names, position=list(q), header=_header(ns_to_stamp(80_000_000))))
    assert harness.spin_until(lambda: len(got) >= 5, 10.0)
    assert [t.transforms[0].header.stamp.nanosec for t in got[3:5]] == [40_000_000, 80_000_000]
    for msg in got[3:5]:   # the reversed message gives the same pose as the ordered one
        r = {t.child_frame_id: t for t in msg.transforms}["panda_link4"].transform.rotation
        want = next(t for t in RobotStateTransforms(m).moving(q) if t.child == "panda_link4")
        assert (r.x, r.y, r.z, r.w) == pytest.approx(want.rotation, abs=1e-12)
    assert node.diag.counts.get("rejected joint state") == 1
    # time going back (a bag played again from its start) does not silence /tf
    states.publish(JointState(name=m.joint_names, position=list(q), header=_header(ns_to_stamp(5_000_000))))
    assert harness.spin_until(lambda: len(got) >= 6, 10.0)
    assert got[5].transforms[0].header.stamp.nanosec == 5_000_000


def _header(stamp):
    from std_msgs.msg import Header

    return Header(stamp=stamp)
