"""The player node, launch-free: recorded QoS (latched topics transient local),
late joiners, start offset with the latched state, topic filter, /clock from
the bag, pause and rate at run time; and the rclpy-free playback core."""
from __future__ import annotations

import pytest
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from rehab_bag.playback import PlaybackError, Schedule, adapted_qos, select_topics
from rehab_bag.player_node import PlayerNode
from rehab_bag.reader import BagStream
from rehab_contracts.qos import LATCHED_QOS, LOOP_QOS, SAFETY_QOS
from rehab_contracts.topics import CLOCK, JOINT_STATES, ROBOT_DESCRIPTION, SAFETY

from .helpers import params


def stamp_ns(msg) -> int:
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


def test_recorded_qos_and_late_joiner(harness, sample):
    from rehab_msgs.msg import SafetyStatus

    h = harness.helper("qos_probe")
    got: list[JointState] = []
    h.create_subscription(JointState, JOINT_STATES, got.append, LOOP_QOS)
    h.create_subscription(String, ROBOT_DESCRIPTION, lambda m: None, LATCHED_QOS)
    h.create_subscription(SafetyStatus, SAFETY, lambda m: None, SAFETY_QOS)
    player = harness.add(PlayerNode(parameter_overrides=params(
        bag_path=str(sample), topics=["/joint_states", "/robot_description", "/rehab/safety"], duration_s=0.2,
        wait_subscribers=1)))
    late: list[String] = []
    assert harness.spin_until(lambda: len(got) > 0, 15)
    info = {t: h.get_publishers_info_by_topic(t)[0].qos_profile for t in player.pubs}
    assert info["/robot_description"].durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert info["/rehab/safety"].durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert info["/joint_states"].durability == DurabilityPolicy.VOLATILE
    assert all(q.reliability == ReliabilityPolicy.RELIABLE for q in info.values())
    assert player.qos["/joint_states"].depth == 2000 and player.qos["/rehab/safety"].depth == 50
    assert harness.spin_until(lambda: player.finished, 20)
    # played, and the node still alive: a late transient-local subscriber gets the URDF
    h.create_subscription(String, ROBOT_DESCRIPTION, late.append, LATCHED_QOS)
    assert harness.spin_until(lambda: late, 5)
    assert late[0].data.startswith("<?xml") or "<robot" in late[0].data
    with BagStream(sample) as bag:
        want = sum(1 for t, log, _ in _logs(bag, "/joint_states") if log < bag.start_ns + 200_000_000)
    # delivery may trail the player's last publish on a loaded machine
    assert harness.spin_until(lambda: len(got) >= player.counts["/joint_states"], 15)
    assert len(got) == player.counts["/joint_states"] == want
    assert [stamp_ns(m) for m in got] == sorted(stamp_ns(m) for m in got)


def _logs(bag, topic):
    yield from bag.messages([topic])


def test_start_offset_hands_over_the_latched_state(harness, sample):
    h = harness.helper("start_probe")
    states: list[JointState] = []
    urdf: list[String] = []
    h.create_subscription(JointState, JOINT_STATES, states.append, LOOP_QOS)
    h.create_subscription(String, ROBOT_DESCRIPTION, urdf.append, LATCHED_QOS)
    player = harness.add(PlayerNode(parameter_overrides=params(
        bag_path=str(sample), topics=["/joint_states", "/robot_description"], start_s=1.0, duration_s=0.1,
        rate=2.0, wait_subscribers=1)))
    assert harness.spin_until(lambda: player.finished and len(states) == player.counts["/joint_states"], 20)
    with BagStream(sample) as bag:
        t0 = bag.start_ns
    assert len(urdf) == 1  # logged at the start of the bag, before start_s: handed over first
    assert min(stamp_ns(m) for m in states) >= t0 + 1_000_000_000
    assert max(stamp_ns(m) for m in states) < t0 + 1_100_000_000
    assert len(states) == 100


def test_clock_from_the_bag_replaces_the_recorded_clock(harness, sample):
    h = harness.helper("clock_probe")
    ticks: list[Clock] = []
    h.create_subscription(Clock, CLOCK, ticks.append, QoSProfile(depth=1000))
    h.create_subscription(JointState, JOINT_STATES, lambda m: None, LOOP_QOS)
    player = harness.add(PlayerNode(parameter_overrides=params(
        bag_path=str(sample), topics=["/joint_states", "/clock"], duration_s=0.3, clock_hz=200.0,
        wait_subscribers=1)))
    assert "/clock" not in player.pubs and player.clock_pub is not None
    assert harness.spin_until(lambda: player.finished, 20)
    harness.spin_for(0.2)
    ns = [t.clock.sec * 10**9 + t.clock.nanosec for t in ticks]
    assert len(ns) >= 10
    assert ns == sorted(ns)
    # the first tick at the start, then bag time as it is played (rate 1, 0.3 s)
    assert player.start_ns <= ns[0] < player.start_ns + 50_000_000
    assert ns[-1] <= player.start_ns + 400_000_000


def test_pause_and_rate_at_run_time(harness, sample):
    h = harness.helper("pause_probe")
    got: list[JointState] = []
    h.create_subscription(JointState, JOINT_STATES, got.append, LOOP_QOS)
    player = harness.add(PlayerNode(parameter_overrides=params(
        bag_path=str(sample), topics=["/joint_states"], paused=True, wait_subscribers=1)))
    harness.spin_for(0.4)
    assert got == [] and not player.finished
    assert player.set_parameters([Parameter("rate", value=500.0)])[0].successful is False  # above 100
    assert player.set_parameters([Parameter("bag_path", value="x")])[0].successful is False  # read-only
    assert player.set_parameters([Parameter("rate", value=20.0)])[0].successful
    assert player.set_parameters([Parameter("paused", value=False)])[0].successful
    assert harness.spin_until(lambda: player.finished, 20)
    assert harness.spin_until(lambda: len(got) >= player.counts["/joint_states"], 10)
    assert len(got) == player.counts["/joint_states"] > 1000


def test_unknown_topic_is_refused(ros_context, sample):
    with pytest.raises(ValueError, match="not in the bag"):
        PlayerNode(parameter_overrides=params(bag_path=str(sample), topics=["/nope"]))


# ---------------------------------------------------------------------------
# the rclpy-free core
# ---------------------------------------------------------------------------
class _Q:
    def __init__(self, reliability, durability, depth=10, history="keep_last"):
        self.reliability, self.durability, self.depth, self.history = reliability, durability, depth, history


def test_adapted_qos_follows_ros2_bag_play():
    assert adapted_qos([]).reliable and not adapted_qos([]).transient_local
    latched = adapted_qos([_Q("reliable", "transient_local", 1), _Q("reliable", "transient_local", 5)])
    assert latched.transient_local and latched.reliable and latched.depth == 5
    mixed = adapted_qos([_Q("reliable", "transient_local"), _Q("best_effort", "volatile")])
    assert not mixed.reliable and not mixed.transient_local
    assert adapted_qos([_Q("reliable", "volatile", 0, "keep_all")]).keep_all


def test_select_topics():
    topics = ["/clock", "/joint_states", "/rehab/command", "/rehab/wrench/pedal"]
    assert select_topics(topics, ["*"]) == topics
    assert select_topics(topics, ["/rehab/*"], ["*/pedal"]) == ["/rehab/command"]
    with pytest.raises(PlaybackError, match="not in the bag"):
        select_topics(topics, ["/typo"])


def test_schedule_rate_pause_and_resume():
    now = [100.0]
    s = Schedule(5_000_000_000, rate=2.0, clock=lambda: now[0])
    assert s.wall_of(6_000_000_000) == pytest.approx(100.5)
    now[0] = 100.25
    assert s.bag_now() == 5_500_000_000
    s.set_rate(1.0)
    assert s.wall_of(6_000_000_000) == pytest.approx(100.75)
    s.pause()
    now[0] = 200.0
    assert s.bag_now() == 5_500_000_000
    s.resume()
    assert s.wall_of(6_000_000_000) == pytest.approx(200.5)
    with pytest.raises(PlaybackError):
        s.set_rate(0.0)
