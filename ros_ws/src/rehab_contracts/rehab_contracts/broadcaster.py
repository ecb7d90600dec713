"""Broadcasters: a loop topic's publisher (joint_state_broadcaster's model).

A loop topic's message is CDR packed from a fixed layout
(:mod:`rehab_contracts.cdr_layout`) by the node that owns the numbers. In a
managed process (:mod:`rehab_contracts.loop_manager`) the broadcaster hands
it to the in-process observers (the recorder) and queues it for DDS readers
outside the process, at the loop rate or the topic's own ``rate_hz``; the
manager sends the queue after the period's write, each publish only while
the period has time for it (else skipped and counted). Alone (``ros2 run``)
it is a DDS publisher that publishes the same CDR raw. The low-rate message
topics (the plant's safety status: ``typed=False``) are also delivered to
the process's loop nodes as messages. :class:`PeriodCost` keeps what each
period's work takes, for the manager's report.
"""
from __future__ import annotations

import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from rclpy.serialization import serialize_message

if TYPE_CHECKING:
    from rehab_contracts.loop_manager import LoopManager


class PeriodCost:
    """Wall time of each period's work, in 5 µs bins up to 10 ms (bounded
    memory however long the loop runs): its percentiles for the report."""

    BIN_NS, BINS = 5_000, 2_000

    def __init__(self) -> None:
        self.hist = [0] * (self.BINS + 1)
        self.n = 0
        self.max_ns = 0

    def add(self, ns: int) -> None:
        self.hist[min(ns // self.BIN_NS, self.BINS)] += 1
        self.n += 1
        if ns > self.max_ns:
            self.max_ns = ns

    def percentile_us(self, q: float) -> float:
        target, seen = q * self.n, 0
        for i, c in enumerate(self.hist):
            seen += c
            if seen >= target and c:
                return (i + 1) * self.BIN_NS / 1e3
        return 0.0

    def summary(self) -> dict[str, str]:
        if not self.n:
            return {}
        return {"period_us_p50": f"{self.percentile_us(0.5):.0f}", "period_us_p99": f"{self.percentile_us(0.99):.0f}",
                "period_us_p999": f"{self.percentile_us(0.999):.0f}", "period_us_max": f"{self.max_ns / 1e3:.0f}"}


class Broadcaster:
    """A loop topic's publisher (module doc). Outside a managed process it
    is a plain DDS publisher that publishes the same CDR raw."""

    #: how often a managed broadcaster looks again whether DDS has readers outside [s]
    RECHECK_S = 0.1

    def __init__(self, node: Any, msg_type: Any, topic: str, qos: Any, manager: LoopManager | None,
                 rate_hz: float = 0.0, typed: bool = True) -> None:
        self.dds = node.create_publisher(msg_type, topic, qos)
        self.topic, self.manager, self.node = topic, manager, node
        # typed: in-process loop nodes get this topic's numbers through the loop, never as messages
        self.typed = typed
        self.rate_hz = float(rate_hz)
        self.published = 0
        self.skipped = 0
        self._dds_readers = True
        self._checked = 0.0
        self._next_ns = 0
        # the in-process observers (the recorder), filled as they subscribe; None: not managed
        self._observers: list[Callable[[bytes], None]] | None = None
        if manager is not None:
            manager.broadcasters[topic].append(self)
            self._observers = manager.observers[topic]

    # ------------------------------------------------------------ publishing
    def publish_cdr(self, data: bytes, stamp_ns: int = 0) -> None:
        """Publish a message given as its CDR (a layout's pack)."""
        observers = self._observers
        if observers is None:
            self.dds.publish(data)
            return
        for observe in observers:
            observe(data)
        if self._dds_readers or time.monotonic() - self._checked >= self.RECHECK_S:
            self._to_dds(data, stamp_ns)

    def publish(self, msg: Any, data: bytes | None = None) -> None:
        """Publish a message object (the low-rate topics: safety status):
        in-process readers get it at once, observers its CDR. `data`: the
        message's CDR when the caller packed it already (a layout's: no
        rclpy serialization, which costs tens of µs a message)."""
        m = self.manager
        if m is None:
            self.dds.publish(msg if data is None else data)
            return
        if not self.typed:
            for handler in m.local.get(self.topic, ()):
                handler(msg)
        observers = m.observers.get(self.topic)
        if observers:
            if data is None:
                data = serialize_message(msg)
            for observe in observers:
                observe(data)
        if self._has_dds_readers():
            self.dds.publish(msg if data is None else data)
            self.published += 1

    def _has_dds_readers(self) -> bool:
        now = time.monotonic()
        if now - self._checked >= self.RECHECK_S:
            self._checked = now
            self._dds_readers = self.dds.get_subscription_count() > self.manager.kept_dds.get(self.topic, 0)
        return self._dds_readers

    def _to_dds(self, data: bytes, stamp_ns: int) -> None:
        if not self._has_dds_readers():
            return
        if self.rate_hz > 0:               # a topic's own rate (joint_state_broadcaster's publish_rate)
            if stamp_ns < self._next_ns:
                return
            self._next_ns = stamp_ns + int(1e9 / self.rate_hz)
        self.manager.outbox.append((self, data))

    # ------------------------------------------------------------ graph
    def get_subscription_count(self) -> int:
        """Readers: in-process consumers and observers, and DDS readers
        outside (not the process's own kept subscriptions)."""
        if self.manager is None:
            return self.dds.get_subscription_count()
        m = self.manager
        local = m.consumers[self.topic] + len(m.observers[self.topic])
        return local + max(0, self.dds.get_subscription_count() - m.kept_dds.get(self.topic, 0))

    def wait_for_all_acked(self, timeout: Any) -> bool:
        return self.dds.wait_for_all_acked(timeout)

    @property
    def topic_name(self) -> str:
        return self.dds.topic_name
