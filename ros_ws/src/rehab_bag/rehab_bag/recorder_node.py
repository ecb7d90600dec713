"""recorder: writes the session to a rosbag2 directory (metadata.yaml + MCAP).

It subscribes to the session topics as raw CDR (no deserialisation), and
writes each message with its own header stamp as the log time (the latest
stamp seen for unstamped messages), so a lockstep session gives the same bag
on every run. It is never waited for: the loop topics' deep reliable history
lets it fall behind without losing a message. On SIGINT/SIGTERM it drains
what is still queued, then closes the bag so the metadata's counts match the
file.

The bag is written off the loop: a message's callback (a DDS delivery, or
in a managed process the loop's broadcaster handing over the CDR it packed)
only appends it to a queue; a writer process of its own
(:mod:`rehab_bag.writer_process`) canonicalises, stamps and writes it, and
closes the chunks. The loop's period never waits for the file.

Killed without warning (SIGKILL, OOM), the recorder's process loses only
what it had not yet handed over: the writer process sees its pipe close,
writes what it got, adds an ERROR on /diagnostics saying the session ended
in a crash and closes the bag. The writer process killed itself leaves
every complete chunk of the MCAP file on disk (a chunk is closed when it
spans ``chunk_s`` of log time or has been open ``chunk_s`` of wall time, and
handed to the OS at once): at most ``chunk_s`` (0.1 s) of the session is
lost, and ``rehab bag recover`` rebuilds the summary and metadata.yaml
(docs/bags.md).
"""
from __future__ import annotations

import time
from datetime import datetime
from pathlib import Path

from rclpy.qos import QoSProfile

from rehab_bag.typestore import rehab_typestore
from rehab_bag.writer import CHUNK_S, has_leading_stamp
from rehab_bag.writer_process import BagWriterProcess
from rehab_contracts.diagnostics import Diagnostics
from rehab_contracts.loop_roles import RECORDER
from rehab_contracts.messages import message_class
from rehab_contracts.node_main import run_node
from rehab_contracts.params import Param, declare_parameters
from rehab_contracts.qos import DIAGNOSTICS_QOS, LATCHED_QOS, LOOP_QOS, SAFETY_QOS
from rehab_contracts.rehab_node import RehabNode
from rehab_contracts.topics import DIAGNOSTICS, LATCHED, SAFETY, SESSION_TOPICS, WRENCH_PREFIX, WRENCH_TYPE

P = Param
PARAMETERS: list[Param] = [
    P("bag_path", "", "bag directory to create; empty = bags/session_<date-time>"),
    P("topics", list(SESSION_TOPICS), "topics to record"),
    P("drain_s", 0.5, "on shutdown, keep reading until no message came for this long [s]", 0.0, 60.0),
    # 5 s: half of what `rehab up` waits for a process to stop before it kills it, so the bag is closed in time
    # even when discovery, on a loaded machine, still lists a publisher whose process has gone
    P("drain_max_s", 5.0, "on shutdown, keep reading at most this long while a node of another process that "
      "publishes the safety status is still in the graph (its last status: the safe state it stopped in) [s]",
      0.0, 30.0),
    P("writer_thread", False, "in a managed loop, frame and send to the writer process from a thread of its own "
      "(true) instead of from the loop's thread between periods (false); a recorder outside a loop always uses "
      "the thread", read_only=True),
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
    loop_role = RECORDER

    def __init__(self, **kwargs) -> None:
        super().__init__("recorder", **kwargs)
        self.diag = Diagnostics(self, hardware_id="rehab_bag")
        self.p = declare_parameters(self, PARAMETERS)
        path = self.p["bag_path"] or f"bags/session_{datetime.now():%Y%m%d_%H%M%S}"
        self.bag_path = Path(path)
        chunk_s = float(self.p["chunk_s"])
        # the bag is written by a process of its own (rehab_bag.writer_process): off the loop
        pumped = self.composed and not self.p["writer_thread"]
        self.writer = BagWriterProcess(self.bag_path, chunk_s, threaded=not pumped)
        if pumped:
            self._manager.on_idle(self.writer.pump, self)
        self.typestore = rehab_typestore()
        self.last_message = time.monotonic()
        self.stop_seen: float | None = None    # the first draining() call: when the stop came
        self.received = 0
        self.received_seen = 0                 # what draining() saw last (last_message: when it changed)
        self.pending: list[str] = []
        for topic in self.p["topics"]:
            msgtype = SESSION_TOPICS.get(topic) or (WRENCH_TYPE if topic.startswith(WRENCH_PREFIX) else None)
            if msgtype:   # known up front: recorded from the first message (a discovered one only from then)
                self.subscribe(topic, msgtype)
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
        cls = message_class(msgtype)
        # Only a leading Header/Time is a stamp: the first bytes of e.g. a
        # std_msgs/String are its length and text. The writer process logs a
        # stamped message at its stamp and writes it in canonical CDR
        # (cdr_canonical): a lockstep session gives the same bytes composed
        # or distributed.
        self.writer.add_topic(topic, msgtype, _qos_yaml(qos), latched=topic in LATCHED,
                              stamped=has_leading_stamp(msgtype, self.typestore))
        # In a managed process a topic published there comes from its
        # broadcaster (the CDR the loop packed: no DDS hop, never lost, never
        # delaying a period); the others come from DDS, raw.
        self.loop_subscription(cls, topic, self.writer.writer_for(topic, self.count), qos, observer=True)

    def discover(self) -> None:
        if not self.pending:
            return
        known = dict(self.get_topic_names_and_types())
        for topic in list(self.pending):
            if topic in known and known[topic]:
                self.subscribe(topic, known[topic][0])
                self.pending.remove(topic)

    def count(self) -> None:
        """One message handed to the writer process (a DDS callback or the loop's broadcaster)."""
        self.received += 1

    def draining(self) -> bool:
        """After a stop signal: go on while messages still came recently, and
        (at most ``drain_max_s``) while a safety publisher of another process
        is still up: every node of a session gets its stop signal at once, and
        the plant's last status (the safe hold it stopped in) comes after its
        hold, however busy the machine is."""
        self.writer.drain()          # the loop has stopped: this thread sends what it left (no-op threaded)
        now = time.monotonic()
        if self.stop_seen is None:
            self.stop_seen = now
        if self.received != self.received_seen:     # messages came since the last call (not timed one by one)
            self.received_seen, self.last_message = self.received, now
        if self.writer.pending or now - self.last_message < self.p["drain_s"]:
            return True
        return now - self.stop_seen < self.p["drain_max_s"] and self.safety_publishers_elsewhere() > 0

    def safety_publishers_elsewhere(self) -> int:
        """Publishers of the safety status whose node is not in this process."""
        executor = self.executor
        here = {n.get_name() for n in executor.get_nodes()} if executor is not None else {self.get_name()}
        return sum(1 for info in self.get_publishers_info_by_topic(SAFETY) if info.node_name not in here)

    def close(self) -> None:
        self.writer.close()
        counts = ", ".join(f"{t}: {n}" for t, n in sorted(self.writer.counts.items()) if n)
        self.get_logger().info(f"closed {self.bag_path} ({self.received} messages; {counts}; "
                               f"lost {self.writer.lost})")


NODE_CLASS = RecorderNode


def main(args: list[str] | None = None) -> int:
    return run_node(RecorderNode, args, drain=RecorderNode.draining, on_exit=RecorderNode.close)

if __name__ == "__main__":
    raise SystemExit(main())
