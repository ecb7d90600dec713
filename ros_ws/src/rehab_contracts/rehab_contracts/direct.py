"""Direct in-process delivery of the loop topics between composed nodes.

When the loop's nodes share one process (the container, ``rehab_contracts.
container``), a step's messages go from node to node through this bus, as
ros2_control's controller manager calls read → update → write without any
middleware in between: no serialisation, no DDS hop on the step's critical
path. Every message is still published on DDS too, for the recorder and
any other reader (``/joint_states``, the wrenches, ``/rehab/command``,
``/rehab/reference``, ``/rehab/interaction``, ``/rehab/pstil``), and nobody
on the loop waits for those readers.

Delivery is FIFO through one queue that the container pumps between its
executor's callbacks, so a composed step runs the same callbacks in the same
causal order as the distributed graph: the same inputs give the same bag
(tested byte for byte against a distributed run). A node publishes with
:meth:`DirectBus.publisher` and subscribes with :meth:`DirectBus.subscription`
(both through :class:`rehab_contracts.rehab_node.RehabNode`); outside a
container those calls are plain rclpy publishers and subscriptions.

A publisher reused from step to step (the plant's JointState) must not be
mutated before its deliveries are pumped: the loop's nodes publish each
topic once per step, and the queue is drained before the next step starts.
"""
from __future__ import annotations

import time
from collections import defaultdict, deque
from collections.abc import Callable
from typing import Any

from rclpy.serialization import serialize_message

_ACTIVE: DirectBus | None = None


def active_bus() -> DirectBus | None:
    """The bus of the container constructing nodes right now, or None."""
    return _ACTIVE


class DirectPublisher:
    """A DDS publisher that also delivers to the composed subscribers."""

    #: how often a publisher looks again whether DDS has readers for it [s]
    RECHECK_S = 0.1

    def __init__(self, bus: DirectBus, pub: Any, topic: str) -> None:
        self.bus, self.dds, self.topic = bus, pub, topic
        bus.local_publishers[topic] += 1
        self._dds_readers = True
        self._checked = 0.0

    def publish(self, msg: Any) -> None:
        """Deliver in-process, and on DDS whenever it has readers (a node or
        tool outside the container; checked every RECHECK_S, so a late
        joiner is served within that). Publishing to no reader costs ~30 µs
        a message here, a third of a composed step."""
        now = time.monotonic()
        if now - self._checked >= self.RECHECK_S:
            self._checked = now
            self._dds_readers = self.dds.get_subscription_count() > self.bus.kept_dds.get(self.topic, 0)
        if self._dds_readers:
            self.dds.publish(msg)
        self.bus.deliver(self.topic, msg)

    def get_subscription_count(self) -> int:
        """Readers of the topic: composed handlers plus DDS readers (the
        composed DDS subscriptions kept for foreign traffic are not readers
        of this publisher's messages: they drop them)."""
        kept = self.bus.kept_dds.get(self.topic, 0)
        local = len(self.bus.handlers[self.topic]) + len(self.bus.observers[self.topic])
        return local + max(0, self.dds.get_subscription_count() - kept)

    @property
    def topic_name(self) -> str:
        return self.dds.topic_name


class DirectSubscription:
    """A composed subscription: local deliveries from the bus; its DDS
    subscription is destroyed once the container knows the topic is
    published locally (or kept, with its own callback, for foreign traffic)."""

    def __init__(self, bus: DirectBus, node: Any, sub: Any, topic: str,
                 dds_callback: Callable[[Any], None] | None) -> None:
        self.bus, self.node, self.dds, self.topic = bus, node, sub, topic
        self.dds_callback = dds_callback

    def get_publisher_count(self) -> int:
        dds = self.dds.get_publisher_count() if self.dds is not None else 0
        return self.bus.local_publishers[self.topic] + dds

    @property
    def topic_name(self) -> str:
        return self.topic


class DirectBus:
    """The queue and routing table of a composed process's loop topics."""

    def __init__(self) -> None:
        self.handlers: dict[str, list[Callable[[Any], None]]] = defaultdict(list)
        #: observers (the recorder): a snapshot at publish time, delivered after the loop's own messages
        self.observers: dict[str, list[Callable[[bytes], None]]] = defaultdict(list)
        self.background: deque[tuple[Callable[[bytes], None], bytes]] = deque()
        self.local_publishers: dict[str, int] = defaultdict(int)
        self.kept_dds: dict[str, int] = {}
        self.subscriptions: list[DirectSubscription] = []
        self.queue: deque[tuple[Callable[[Any], None], Any]] = deque()
        self.delivered = 0
        self.on_error: Callable[[Callable, BaseException], None] | None = None

    # ------------------------------------------------------------ building
    def __enter__(self) -> DirectBus:
        global _ACTIVE
        _ACTIVE = self
        return self

    def __exit__(self, *exc: Any) -> None:
        global _ACTIVE
        _ACTIVE = None

    def publisher(self, pub: Any, topic: str) -> DirectPublisher:
        return DirectPublisher(self, pub, topic)

    def subscription(self, node: Any, sub: Any, topic: str, callback: Callable[[Any], None],
                     dds_callback: Callable[[Any], None] | None = None,
                     background: bool = False) -> DirectSubscription:
        """`background`: an observer, not part of the loop: it gets the
        message serialized at publish time (a snapshot: publishers reuse
        their message objects) and only once the loop's own deliveries are
        done, so it never delays a step."""
        (self.observers if background else self.handlers)[topic].append(callback)
        s = DirectSubscription(self, node, sub, topic, dds_callback)
        self.subscriptions.append(s)
        return s

    def finalize(self) -> list[str]:
        """After every composed node exists: drop the DDS subscriptions of
        topics published in this process (they would deliver every message a
        second time), or hand them to their foreign-traffic callback."""
        routed = []
        for s in self.subscriptions:
            if self.local_publishers[s.topic] == 0 or s.dds is None:
                continue
            if s.dds_callback is not None:
                s.dds.callback = s.dds_callback  # foreign publishers only (e.g. a second commander)
                self.kept_dds[s.topic] = self.kept_dds.get(s.topic, 0) + 1
            else:
                s.node.destroy_subscription(s.dds)
                s.dds = None
            routed.append(s.topic)
        return sorted(set(routed))

    # ------------------------------------------------------------ running
    def deliver(self, topic: str, msg: Any) -> None:
        for h in self.handlers.get(topic, ()):
            self.queue.append((h, msg))
        observers = self.observers.get(topic)
        if observers:
            data = serialize_message(msg)
            for h in observers:
                self.background.append((h, data))

    def pending(self) -> bool:
        return bool(self.queue) or bool(self.background)

    def critical(self) -> bool:
        return bool(self.queue)

    def pump(self, budget_s: float = 0.002, background: bool = True) -> int:
        """Deliver queued messages for up to `budget_s` of wall time (then
        the container serves its executor: services, parameters, timers):
        the loop's own first, then (`background`) the observers' for up to
        as long again. A lockstep loop's queue is never empty (each step's
        deliveries make the next step's), so waiting for it to empty kept
        the recorder's whole session in memory until the plant finished: a
        killed process lost all of it. (The realtime loop pumps the loop and
        the observers itself, the observers in what is left of a period.)"""
        n = self._drain(self.queue, budget_s)
        if background:
            n += self._drain(self.background, budget_s)
        return n

    def _drain(self, q: deque, budget_s: float) -> int:
        n = 0
        end = time.perf_counter() + budget_s
        while q:
            h, msg = q.popleft()
            try:
                h(msg)
            except Exception as exc:  # noqa: BLE001 - a node's bug must not stop the plant's safe state
                if self.on_error is None:
                    raise
                self.on_error(h, exc)
            n += 1
            if not (n & 15) and time.perf_counter() > end:
                break
        self.delivered += n
        return n
