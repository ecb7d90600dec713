"""TimedReader: messages taken with when each was sent (DDS's source
timestamp), under both of the graph's executors (the EventsExecutor fails
on rclpy's own two-argument callbacks and refuses guard conditions)."""
from __future__ import annotations

import time

import pytest

from rehab_contracts.node_main import make_executor
from rehab_contracts.qos import LOOP_QOS
from rehab_contracts.timed_reader import TimedReader


@pytest.mark.parametrize("kind", ["events", "single"])
def test_every_message_is_taken_with_the_time_it_was_sent(ros_context, kind):
    import rclpy
    from std_msgs.msg import Int32

    node = rclpy.create_node(f"timed_reader_probe_{kind}")
    executor = make_executor(kind)
    executor.add_node(node)
    taken: list[tuple[int, int]] = []
    reader = TimedReader(node, Int32, "timed_reader_probe", LOOP_QOS,
                         lambda: taken.extend((m.data, info["source_timestamp"]) for m, info in reader.take()))
    pub = node.create_publisher(Int32, "timed_reader_probe", LOOP_QOS)

    def spin_until(cond, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end and not cond():
            executor.spin_once(timeout_sec=0.01)
        return cond()

    try:
        assert spin_until(lambda: reader.get_publisher_count() >= 1, 10.0)
        sent = []
        for i in range(20):
            before = time.time_ns()
            pub.publish(Int32(data=i))
            sent.append((before, time.time_ns()))
        assert spin_until(lambda: len(taken) == 20, 20.0), taken
        assert [d for d, _ in taken] == list(range(20))          # every one, in order, once
        for (before, after), (_, ts) in zip(sent, taken, strict=True):
            assert before <= ts <= after                         # stamped by the writer as it sent
    finally:
        reader.close()
        assert not reader._thread.is_alive()                     # noqa: SLF001 - the waiting thread ended
        executor.remove_node(node)
        node.destroy_node()
        executor.shutdown()
