"""A DDS reader whose messages are taken with their message info (when
each was sent: DDS's source timestamp), under any executor.

rclpy hands a subscription callback the message info when the callback
takes two arguments, but the EventsExecutor the graph runs on (rclpy 7.1)
fails on such a callback (``SystemError: null argument to internal
routine``) and refuses guard conditions. So the reader lives on a node of
its own that no executor spins; a thread waits on it (rcl's wait set, the
GIL released) and, when a message is there, hands `on_ready` to the
executor as a task (``Executor.create_task`` is thread-safe in both of
rclpy's executors), which takes every message with :meth:`TimedReader.take`.
The thread waits for that task to finish before it waits again, so one
batch is taken per wake and nothing spins.
"""
from __future__ import annotations

import threading
from collections.abc import Callable, Iterator
from typing import Any

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node


class TimedReader:
    """`msg_type` on `topic` with `qos`, read beside `node` (its context and
    executor); `on_ready()` runs in the executor when messages are waiting."""

    def __init__(self, node: Node, msg_type: Any, topic: str, qos: Any, on_ready: Callable[[], None]) -> None:
        self.node = node
        self.on_ready = on_ready
        self.reader_node = Node(f"{node.get_name()}_timed_reader", context=node.context,
                                start_parameter_services=False)
        self.subscription = self.reader_node.create_subscription(msg_type, topic, lambda _m: None, qos)
        self._stop = _rclpy.GuardCondition(node.context.handle)
        self._done = threading.Event()
        self._closing = False
        self._thread = threading.Thread(target=self._wait, name=f"{topic} reader", daemon=True)
        self._thread.start()

    # the subscription's own face, for code that counts publishers
    def get_publisher_count(self) -> int:
        return self.subscription.get_publisher_count()

    def take(self) -> Iterator[tuple[Any, dict[str, Any]]]:
        """Every message the reader holds now, each with its message info."""
        sub = self.subscription
        while not self._closing:
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
            if taken is None:
                return
            yield taken

    def _wait(self) -> None:
        wait_set = _rclpy.WaitSet(1, 1, 0, 0, 0, 0, self.node.context.handle)
        while not self._closing:
            wait_set.clear_entities()
            with self.subscription.handle:
                wait_set.add_subscription(self.subscription.handle)
            wait_set.add_guard_condition(self._stop)
            wait_set.wait(-1)
            if self._closing:
                return
            self._done.clear()
            executor = self.node.executor
            if executor is None:
                return
            executor.create_task(self._run)
            self._done.wait()

    def _run(self) -> None:
        try:
            self.on_ready()
        finally:
            self._done.set()

    def close(self) -> None:
        """Stop the thread, destroy the reader's node (idempotent)."""
        if self._closing:
            return
        self._closing = True
        self._stop.trigger_guard_condition()
        self._done.set()
        self._thread.join(timeout=5.0)
        self.reader_node.destroy_node()  # type: ignore[no-untyped-call]
