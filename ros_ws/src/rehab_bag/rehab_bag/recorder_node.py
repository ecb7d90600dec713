"""recorder: writes the session to a rosbag2 directory (metadata.yaml + MCAP).

It subscribes to the session topics as raw CDR (no deserialisation), and
writes each message with its own header stamp as the log time (the latest
stamp seen for unstamped messages), so a lockstep session gives the same bag
on every run. It is never waited for: the loop topics' deep reliable history
lets it fall behind without losing a message. On SIGINT/SIGTERM it drains
what is still queued, then closes the bag so the metadata's counts match the
file.

Killed without warning (SIGKILL, OOM, power cut of the process), it leaves
every complete chunk of the MCAP file on disk: the writer closes a chunk
when it spans ``chunk_s`` of log time or has been open ``chunk_s`` of wall
time (a wall-clock timer closes it when messages stop coming), and hands it
to the OS at once. So at most ``chunk_s`` (0.1 s) of the session is lost,
plus what DDS had delivered but the recorder not yet taken; ``rehab bag
recover`` then rebuilds the summary and metadata.yaml (docs/bags.md).
"""
from __future__ import annotations

import time
from datetime import datetime
from pathlib import Path

from rclpy.qos import QoSProfile

from rehab_bag.cdr_canonical import canonical_function
from rehab_bag.writer import CHUNK_S, SessionBagWriter, has_leading_stamp, stamp_ns_from_cdr
from rehab_contracts.diagnostics import Diagnostics
from rehab_contracts.messages import message_class
from rehab_contracts.node_main import WALL_CLOCK, run_node
from rehab_contracts.params import Param, declare_parameters
from rehab_contracts.qos import DIAGNOSTICS_QOS, LATCHED_QOS, LOOP_QOS, SAFETY_QOS
from rehab_contracts.rehab_node import RehabNode
from rehab_contracts.topics import (
    CLOCK,
    COMMAND,
    DIAGNOSTICS,
    INTERACTION,
    JOINT_STATES,
    MODE,
    PATIENT_EFFORT,
    PLAN,
    PSTIL,
    REFERENCE,
    ROBOT_DESCRIPTION,
    SAFETY,
    TF,
    TF_STATIC,
    WRENCH_PREFIX,
)

# The session topics and their types; anything else is found in the graph.
SESSION_TOPICS: dict[str, str] = {
    JOINT_STATES: "sensor_msgs/msg/JointState",
    COMMAND: "rehab_msgs/msg/EffortCommand",
    REFERENCE: "rehab_msgs/msg/Reference",
    WRENCH_PREFIX + "pedal": "geometry_msgs/msg/WrenchStamped",
    PATIENT_EFFORT: "sensor_msgs/msg/JointState",
    INTERACTION: "rehab_msgs/msg/InteractionState",
    PSTIL: "rehab_msgs/msg/PstilState",
    MODE: "rehab_msgs/msg/ControlMode",
    PLAN: "rehab_msgs/msg/ExercisePlan",
    SAFETY: "rehab_msgs/msg/SafetyStatus",
    DIAGNOSTICS: "diagnostic_msgs/msg/DiagnosticArray",
    ROBOT_DESCRIPTION: "std_msgs/msg/String",
    CLOCK: "rosgraph_msgs/msg/Clock",
    TF: "tf2_msgs/msg/TFMessage",
    TF_STATIC: "tf2_msgs/msg/TFMessage",
}
LATCHED = {MODE, PLAN, ROBOT_DESCRIPTION, TF_STATIC}

P = Param
PARAMETERS: list[Param] = [
    P("bag_path", "", "bag directory to create; empty = bags/session_<date-time>"),
    P("topics", list(SESSION_TOPICS), "topics to record"),
    P("drain_s", 0.5, "on shutdown, keep reading until no message came for this long [s]", 0.0, 60.0),
    P("chunk_s", CHUNK_S, "write the bag in chunks of at most this much log (and wall) time, each handed to "
      "the OS when complete: what a killed recorder loses at most [s]", 0.01, 10.0, read_only=True),
]


def _qos_yaml(qos: QoSProfile) -> str:
    """The offered QoS as rosbag2 writes it into metadata.yaml."""
    return (f"- history: {int(qos.history)}\n  depth: {qos.depth}\n  reliability: {int(qos.reliability)}\n"
            f"  durability: {int(qos.durability)}\n  deadline:\n    sec: 0\n    nsec: 0\n"
            "  lifespan:\n    sec: 0\n    nsec: 0\n  liveliness: 0\n  liveliness_lease_duration:\n"
            "    sec: 0\n    nsec: 0\n  avoid_ros_namespace_conventions: false\n")


class RecorderNode(RehabNode):
    def __init__(self, **kwargs) -> None:
        super().__init__("recorder", **kwargs)
        self.diag = Diagnostics(self, hardware_id="rehab_bag")
        self.p = declare_parameters(self, PARAMETERS)
        path = self.p["bag_path"] or f"bags/session_{datetime.now():%Y%m%d_%H%M%S}"
        self.bag_path = Path(path)
        chunk_s = float(self.p["chunk_s"])
        self.writer = SessionBagWriter(self.bag_path, chunk_s=chunk_s, chunk_wall_s=chunk_s)
        # a chunk open while nothing comes is written after chunk_s of wall time
        self.create_timer(chunk_s / 2, self.writer.flush_if_due, clock=WALL_CLOCK)
        self.last_stamp_ns = 0
        self.last_message = time.monotonic()
        self.received = 0
        self.canon: dict[str, object] = {}
        self.pending: list[str] = []
        for topic in self.p["topics"]:
            if topic in SESSION_TOPICS:
                self.subscribe(topic, SESSION_TOPICS[topic])
            else:
                self.pending.append(topic)
        if self.pending:
            self.create_timer(0.2, self.discover)
        self.get_logger().info(f"recording {len(self.p['topics'])} topics to {self.bag_path}")

    def qos_for(self, topic: str) -> QoSProfile:
        if topic in LATCHED:
            return LATCHED_QOS
        if topic == SAFETY:
            return SAFETY_QOS
        if topic == DIAGNOSTICS:
            return DIAGNOSTICS_QOS
        return LOOP_QOS

    def subscribe(self, topic: str, msgtype: str) -> None:
        qos = self.qos_for(topic)
        self.writer.add_topic(topic, msgtype, _qos_yaml(qos))
        cls = message_class(msgtype)
        # Only a leading Header/Time is a stamp: the first bytes of e.g. a
        # std_msgs/String are its length and text.
        stamped = has_leading_stamp(msgtype, self.writer.typestore)
        # Composed with the loop (a container), a topic published in this
        # process comes from the direct bus (serialized at publish time, after
        # the loop's own deliveries: no DDS hop, never lost, never delaying a
        # step); the others come from DDS, raw.
        # Every message is written in canonical CDR (cdr_canonical): a
        # lockstep session gives the same bytes composed or distributed.
        self.canon[topic] = canonical_function(self.writer.typestore, msgtype)
        self.loop_subscription(cls, topic, lambda data, t=topic, s=stamped: self.on_message(t, data, s), qos,
                               observer=True)

    def discover(self) -> None:
        if not self.pending:
            return
        known = dict(self.get_topic_names_and_types())
        for topic in list(self.pending):
            if topic in known and known[topic]:
                self.subscribe(topic, known[topic][0])
                self.pending.remove(topic)

    def on_message(self, topic: str, data: bytes, stamped: bool = True) -> None:
        # A stamped message is logged at its stamp, 0 included (step 0 of a
        # lockstep session); an unstamped one — or a latched configuration
        # message (mode, plan) whose header was left at zero — at the latest
        # stamp seen.
        stamp = stamp_ns_from_cdr(data) if stamped else None
        if stamp is None or (stamp == 0 and topic in LATCHED):
            stamp = self.last_stamp_ns
        else:
            self.last_stamp_ns = max(self.last_stamp_ns, stamp)
        self.writer.write_raw(topic, stamp, self.canon[topic](data))
        self.received += 1
        self.last_message = time.monotonic()

    def draining(self) -> bool:
        """After a stop signal: go on while messages still came recently."""
        return time.monotonic() - self.last_message < self.p["drain_s"]

    def close(self) -> None:
        self.writer.close()
        counts = ", ".join(f"{t}: {n}" for t, n in sorted(self.writer.counts.items()) if n)
        self.get_logger().info(f"closed {self.bag_path} ({self.received} messages; {counts})")


NODE_CLASS = RecorderNode


def main(args: list[str] | None = None) -> int:
    return run_node(RecorderNode, args, drain=RecorderNode.draining, on_exit=RecorderNode.close)

if __name__ == "__main__":
    raise SystemExit(main())
