"""The recorder node, launch-free: publish a known session, close the bag as
run_node's on_exit does, read it back with rosbags and with the mcap reader.
And the installed recorder killed (SIGKILL) in a separate process while a
1 kHz publisher runs: what survives, ``rehab bag recover``, ``rehab analyze``."""
from __future__ import annotations

import gc

import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from node_harness import LEG_URDF, params
from rosbags.highlevel import AnyReader
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from rehab_bag.recorder_node import RecorderNode
from rehab_bag.typestore import rehab_typestore
from rehab_contracts.messages import message_class
from rehab_contracts.qos import DIAGNOSTICS_QOS, LATCHED_QOS, LOOP_QOS
from rehab_contracts.stamps import ns_to_stamp
from rehab_contracts.topics import CLOCK, COMMAND, DIAGNOSTICS, JOINT_STATES, MODE, REFERENCE, ROBOT_DESCRIPTION
from rehab_msgs.msg import ControlMode, EffortCommand, Reference

NAMES = ["hip_flexion", "knee_flexion"]
MS = 1_000_000
T0 = 3 * 10**9 + 1  # stamps start at 3 s (+1 ns: the nanoseconds must survive)
# topic -> (type, number of messages, stamp of message i [ns])
SESSION = {
    JOINT_STATES: ("sensor_msgs/msg/JointState", 30, lambda i: T0 + i * MS),
    COMMAND: ("rehab_msgs/msg/EffortCommand", 20, lambda i: T0 + i * MS),
    REFERENCE: ("rehab_msgs/msg/Reference", 25, lambda i: T0 + (i + 1) * MS),
    DIAGNOSTICS: ("diagnostic_msgs/msg/DiagnosticArray", 4, lambda i: T0 + 7 * i * MS + 300_000),
}
QOS = {JOINT_STATES: LOOP_QOS, COMMAND: LOOP_QOS, REFERENCE: LOOP_QOS,
       DIAGNOSTICS: DIAGNOSTICS_QOS}


def make(topic: str, i: int):
    ns = SESSION[topic][2](i)
    if topic == JOINT_STATES:
        m = JointState(name=NAMES, position=[0.5 + i / 1024, -1.0 + i / 2048], velocity=[i / 8, -i / 16],
                       effort=[float(i), -float(i)])
        m.header.frame_id = "base_link"
    elif topic == COMMAND:
        m = EffortCommand(step=i, name=NAMES, effort=[10.0 + i, -5.0 - i / 4], law="computed_torque")
    elif topic == REFERENCE:
        m = Reference(step=i + 1, name=NAMES[::-1], position=[-1.0 + i / 64, 0.5], velocity=[0.25, i / 32],
                      acceleration=[0.0, -1.0], method=Reference.METHOD_ANALYTIC, plan_id="zhang2011_circle",
                      repetition=i // 10)
    else:
        m = DiagnosticArray(status=[DiagnosticStatus(
            level=DiagnosticStatus.WARN, name=f"controller: rejected reference {i}", message="holding",
            hardware_id="rehab_control", values=[KeyValue(key="count", value=str(i + 1))])])
    m.header.stamp = ns_to_stamp(ns)
    return m


def check_payload(topic: str, i: int, got) -> None:
    """A decoded message (rosbags or mcap_ros2 object) equals what was sent."""
    sent = make(topic, i)
    assert got.header.stamp.sec == sent.header.stamp.sec
    assert got.header.stamp.nanosec == sent.header.stamp.nanosec
    if topic == JOINT_STATES:
        assert list(got.name) == NAMES and got.header.frame_id == "base_link"
        for f in ("position", "velocity", "effort"):
            np.testing.assert_array_equal(np.asarray(getattr(got, f)), np.asarray(getattr(sent, f)))
    elif topic == COMMAND:
        assert got.step == i and list(got.name) == NAMES and got.law == "computed_torque"
        np.testing.assert_array_equal(np.asarray(got.effort), np.asarray(sent.effort))
    elif topic == REFERENCE:
        assert got.step == i + 1 and list(got.name) == NAMES[::-1]
        assert got.method == Reference.METHOD_ANALYTIC and got.plan_id == "zhang2011_circle"
        assert got.repetition == i // 10
        for f in ("position", "velocity", "acceleration"):
            np.testing.assert_array_equal(np.asarray(getattr(got, f)), np.asarray(getattr(sent, f)))
    else:
        (status,) = got.status
        assert status.name == f"controller: rejected reference {i}" and status.message == "holding"
        assert status.level in (1, b"\x01")
        assert [(v.key, v.value) for v in status.values] == [("count", str(i + 1))]


class Session:
    """Helper publishers of every session topic, matched with the recorder."""

    def __init__(self, harness, tmp_path, topics=tuple(SESSION), **overrides) -> None:
        self.harness = harness
        self.bag = tmp_path / "session"
        n = harness.helper("session_probe")
        self.pubs = {t: n.create_publisher(message_class(SESSION[t][0]), t, QOS[t]) for t in topics}
        self.pubs[ROBOT_DESCRIPTION] = n.create_publisher(String, ROBOT_DESCRIPTION, LATCHED_QOS)
        self.pubs[MODE] = n.create_publisher(ControlMode, MODE, LATCHED_QOS)
        self.node = harness.add(RecorderNode(parameter_overrides=params(bag_path=str(self.bag), **overrides)))
        assert harness.spin_until(lambda: all(p.get_subscription_count() >= 1 for p in self.pubs.values()))

    def wait_received(self, n: int) -> None:
        assert self.harness.spin_until(lambda: self.node.received >= n, timeout=10.0), \
            f"recorder got {self.node.received} of {n}"
        self.harness.spin_for(0.05)
        assert self.node.received == n

    def metadata(self) -> dict:
        return yaml.safe_load((self.bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]

    def mcap_path(self):
        (f,) = self.metadata()["relative_file_paths"]
        return self.bag / f


@pytest.fixture
def recorded(harness, tmp_path):
    s = Session(harness, tmp_path)
    # Interleave the topics as a session does.
    total = 0
    for i in range(max(n for _, n, _ in SESSION.values())):
        for topic, (_, n, _) in SESSION.items():
            if i < n:
                s.pubs[topic].publish(make(topic, i))
                total += 1
    s.wait_received(total)
    s.node.close()  # what run_node's on_exit does
    return s


EXPECTED = {t: n for t, (_, n, _) in SESSION.items()}


def test_metadata_counts_match_the_file(recorded):
    meta = recorded.metadata()
    assert meta["storage_identifier"] == "mcap"
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    # Every session topic is in the bag; the ones nobody published are empty.
    assert {t: c for t, c in counts.items() if c} == EXPECTED
    assert counts[ROBOT_DESCRIPTION] == 0 and counts[CLOCK] == 0
    assert meta["message_count"] == sum(EXPECTED.values())
    assert meta["starting_time"]["nanoseconds_since_epoch"] == T0
    assert meta["duration"]["nanoseconds"] == 29 * MS
    types = {t["topic_metadata"]["name"]: t["topic_metadata"]["type"] for t in meta["topics_with_message_count"]}
    assert all(types[t] == SESSION[t][0] for t in SESSION)
    with recorded.mcap_path().open("rb") as f:
        summary = make_reader(f).get_summary()
    in_file = {c.topic: summary.statistics.channel_message_counts.get(cid, 0) for cid, c in summary.channels.items()}
    assert in_file == counts
    assert recorded.node.writer.counts == counts


def test_bag_reads_back_with_rosbags(recorded):
    got: dict[str, list] = {}
    with AnyReader([recorded.bag], default_typestore=rehab_typestore()) as reader:
        for conn, log_ns, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            assert conn.msgtype == SESSION[conn.topic][0]
            assert log_ns == msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec  # log time = stamp
            got.setdefault(conn.topic, []).append(msg)
    assert {t: len(v) for t, v in got.items()} == EXPECTED
    for topic, msgs in got.items():
        for i, m in enumerate(msgs):
            check_payload(topic, i, m)


def test_bag_reads_back_with_the_mcap_reader(recorded):
    got: dict[str, list] = {}
    with recorded.mcap_path().open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
            assert schema.encoding == "ros2msg" and channel.message_encoding == "cdr"
            assert schema.name == SESSION[channel.topic][0]
            stamp = decoded.header.stamp.sec * 10**9 + decoded.header.stamp.nanosec
            assert message.log_time == stamp == SESSION[channel.topic][2](len(got.get(channel.topic, [])))
            got.setdefault(channel.topic, []).append(decoded)
    assert {t: len(v) for t, v in got.items()} == EXPECTED
    for topic, msgs in got.items():
        for i, m in enumerate(msgs):
            check_payload(topic, i, m)


def test_unstamped_messages_get_the_latest_stamp(harness, tmp_path):
    s = Session(harness, tmp_path, topics=(JOINT_STATES,))
    s.pubs[JOINT_STATES].publish(make(JOINT_STATES, 7))
    s.wait_received(1)
    urdf = LEG_URDF.read_text()
    s.pubs[ROBOT_DESCRIPTION].publish(String(data=urdf))  # std_msgs/String: no header at all
    s.pubs[MODE].publish(ControlMode(law="pd_gravity"))   # a header left at zero
    s.wait_received(3)
    s.node.close()
    with AnyReader([s.bag], default_typestore=rehab_typestore()) as reader:
        got = {c.topic: (log, reader.deserialize(raw, c.msgtype)) for c, log, raw in reader.messages()}
    latest = SESSION[JOINT_STATES][2](7)
    assert got[ROBOT_DESCRIPTION][0] == latest
    assert got[ROBOT_DESCRIPTION][1].data == urdf
    assert got[MODE][0] == latest
    assert got[MODE][1].law == "pd_gravity"


def test_existing_bag_path_is_refused(harness, tmp_path):
    old = tmp_path / "old_session"
    old.mkdir()
    (old / "metadata.yaml").write_text("keep me\n")
    with pytest.raises(FileExistsError, match="exists already; refusing to overwrite"):
        RecorderNode(parameter_overrides=params(bag_path=str(old)))
    gc.collect()  # the half-built node
    assert (old / "metadata.yaml").read_text() == "keep me\n"
    assert sorted(p.name for p in old.iterdir()) == ["metadata.yaml"]


# ---------------------------------------------------------------------------
# the recorder killed: real processes (the installed recorder, a 1 kHz publisher), SIGKILL
# ---------------------------------------------------------------------------
PUBLISHER = """
import sys, time
import numpy as np
import rclpy
from sensor_msgs.msg import JointState
from rehab_contracts.qos import LOOP_QOS
from rehab_contracts.stamps import ns_to_stamp

duration_s, out = float(sys.argv[1]), sys.argv[2]
rclpy.init()
node = rclpy.create_node("joint_state_publisher")
pub = node.create_publisher(JointState, "/joint_states", LOOP_QOS)
deadline = time.monotonic() + 30.0
while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
    time.sleep(0.01)
print(f"publishing to {pub.get_subscription_count()} subscriber(s)", flush=True)
msg = JointState(name=["hip", "knee"])
stamps = []
t0 = time.monotonic()
i = 0
while time.monotonic() - t0 < duration_s:
    due = t0 + i * 1e-3  # 1 kHz
    now = time.monotonic()
    if now < due:
        time.sleep(due - now)
    ns = time.time_ns()  # stamped with the wall clock: what was published before the kill is known
    msg.header.stamp = ns_to_stamp(ns)
    msg.position = [float(i), -float(i)]
    pub.publish(msg)
    stamps.append(ns)
    i += 1
np.save(out, np.asarray(stamps, dtype=np.int64))
print(f"published {i}", flush=True)
node.destroy_node()
rclpy.shutdown()
"""
#: the writer's bound (one chunk of 0.1 s) plus what DDS and the executor hold on a loaded machine
LOSS_BOUND_S = 0.1 + 0.1


@pytest.fixture(scope="module")
def killed_recording(tmp_path_factory):
    """(bag, stamps of every published message [ns], wall time of the SIGKILL [ns])."""
    import os
    import signal
    import subprocess
    import sys
    import time

    from playback.helpers import domain, env_for, executable

    env = env_for(domain(33))
    base = tmp_path_factory.mktemp("killed")
    bag = base / "session"
    rec = subprocess.Popen([str(executable("recorder")), "--ros-args", "-p", f"bag_path:={bag}"], env=env,
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    pub = subprocess.Popen([sys.executable, "-c", PUBLISHER, "4.0", str(base / "stamps.npy")], env=env,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        started = pub.stdout.readline()
        assert started.startswith("publishing to 1 subscriber"), started + pub.stderr.read()
        time.sleep(2.5)  # a session of ~2.5 s, then the recorder dies without warning
        kill_ns = time.time_ns()
        os.killpg(rec.pid, signal.SIGKILL)     # the recorder and its writer process, without warning
        rec.wait(timeout=10)
        out, err = pub.communicate(timeout=60)
        assert pub.returncode == 0, out + err
    finally:
        for p in (rec, pub):
            if p.poll() is None:
                p.kill()
                p.wait(timeout=10)
    assert rec.returncode == -signal.SIGKILL
    return bag, np.load(base / "stamps.npy"), kill_ns


def _copy(recording, tmp_path):
    import shutil

    bag = tmp_path / "session"
    shutil.copytree(recording[0], bag)
    return bag


def _recovered_states(bag) -> np.ndarray:
    """Index (position[0]) of every /joint_states message the raw read of an unclosed bag finds."""
    from rehab_bag.reader import BagStream

    with BagStream(bag, read_unclosed=True) as b:
        assert b.unclosed is not None
        return np.array([int(m.position[0]) for _, _, m in b.decoded([JOINT_STATES])], dtype=np.int64)


def test_a_killed_recorder_loses_at_most_its_last_chunk(killed_recording):
    bag, stamps, kill_ns = killed_recording
    assert not (bag / "metadata.yaml").exists()  # killed: never closed
    got = _recovered_states(bag)
    before_kill = int(np.sum(stamps < kill_ns))
    # every message up to the last one recovered is there: none lost while running
    np.testing.assert_array_equal(got, np.arange(got.size))
    lost = before_kill - got.size
    lost_s = (kill_ns - stamps[got.size - 1]) * 1e-9
    print(f"\nSIGKILL after {before_kill} published messages: recovered {got.size}, lost {lost} "
          f"({lost_s * 1e3:.0f} ms of the session)")
    assert 0 <= lost and lost_s <= LOSS_BOUND_S


def test_recover_makes_the_killed_bag_readable(killed_recording, tmp_path):
    from mcap.reader import make_reader
    from playback.helpers import env_for, rehab

    bag = _copy(killed_recording, tmp_path)
    n = _recovered_states(bag).size
    r = rehab("bag", "recover", str(bag), env=env_for(0))
    assert r.returncode == 0 and r.stdout.startswith(f"{bag}: recovered "), r.stdout + r.stderr
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    assert counts[JOINT_STATES] == n and meta["message_count"] == sum(counts.values())
    with AnyReader([bag], default_typestore=rehab_typestore()) as reader:
        assert {c.topic: c.msgcount for c in reader.connections} == counts
        seen: dict[str, int] = {}
        for conn, _, _ in reader.messages():
            seen[conn.topic] = seen.get(conn.topic, 0) + 1
    assert seen == {t: c for t, c in counts.items() if c}
    (name,) = meta["relative_file_paths"]
    with (bag / name).open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert {c.topic: summary.statistics.channel_message_counts.get(cid, 0)
                for cid, c in summary.channels.items()} == counts
        assert sum(1 for _ in reader.iter_messages()) == meta["message_count"]


def test_rehab_analyze_reads_the_killed_bag_then_the_recovered_one(killed_recording, tmp_path):
    import json

    from playback.helpers import env_for, rehab

    bag = _copy(killed_recording, tmp_path)
    n = _recovered_states(bag).size
    env = env_for(0)
    r = rehab("analyze", str(bag), "--json", env=env)
    assert r.returncode == 0, r.stderr
    assert r.stderr.startswith("rehab analyze: bag not closed (recorder killed?): recovered ")
    assert r.stderr.strip().endswith(f"run `rehab bag recover {bag}` to repair it") and r.stderr.count("\n") == 1
    before = json.loads(r.stdout)
    assert before["state_samples"] == n and before["topics"][JOINT_STATES] == n
    assert rehab("bag", "recover", str(bag), env=env).returncode == 0
    r = rehab("analyze", str(bag), "--json", env=env)
    assert r.returncode == 0 and r.stderr == ""
    after = json.loads(r.stdout)
    assert after["state_samples"] == n and after["per_joint"] == before["per_joint"]


def test_after_a_stop_the_recorder_waits_for_the_safety_publishers_of_other_processes(harness, tmp_path):
    """Every node of a distributed session gets its stop signal at once: the
    recorder keeps reading while a node outside its process still publishes
    the safety status (the plant's last status comes after its hold), and
    ends once that node is gone — or after drain_max_s."""
    import time

    import rclpy

    from rehab_contracts.qos import SAFETY_QOS
    from rehab_contracts.topics import SAFETY
    from rehab_msgs.msg import SafetyStatus

    s = Session(harness, tmp_path, topics=(JOINT_STATES,), drain_s=0.0)
    plant = rclpy.create_node("plant_elsewhere")     # not in the recorder's executor: "another process"
    pub = plant.create_publisher(SafetyStatus, SAFETY, SAFETY_QOS)
    assert harness.spin_until(lambda: s.node.safety_publishers_elsewhere() == 1)
    harness.spin_for(0.05)
    assert s.node.draining()                        # quiet, but the plant is still up
    pub.publish(SafetyStatus(state=SafetyStatus.STATE_SAFE_HOLD, reason="plant stopped mid-session"))
    assert harness.spin_until(lambda: s.node.received == 1)
    harness.spin_for(0.05)
    assert s.node.draining()                        # its status is in, the plant is still up
    plant.destroy_node()
    assert harness.spin_until(lambda: not s.node.draining(), timeout=15.0)
    s.node.close()
    assert s.node.writer.counts[SAFETY] == 1
    # a publisher that never goes: the drain ends after drain_max_s
    s2 = Session(harness, tmp_path / "two", topics=(JOINT_STATES,), drain_s=0.0, drain_max_s=0.3)
    stays = rclpy.create_node("plant_that_stays")
    stays.create_publisher(SafetyStatus, SAFETY, SAFETY_QOS)
    assert harness.spin_until(lambda: s2.node.safety_publishers_elsewhere() == 1)
    t0 = time.monotonic()
    assert s2.node.draining()
    assert harness.spin_until(lambda: not s2.node.draining(), timeout=15.0)
    assert time.monotonic() - t0 >= 0.3
    s2.node.close()
    stays.destroy_node()
