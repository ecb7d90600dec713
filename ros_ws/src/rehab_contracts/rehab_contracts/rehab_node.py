"""The base of the stack's nodes: what run_node and the container need of a
node, loop topics that go direct when composed, and the start gate.

- A node's name is its class's default, or the one a container gives it
  (``node_name``): one process can hold several nodes, as rclcpp's
  component container does, each with its own name, parameters, topics and
  services.
- Loop topics (:meth:`loop_publisher`, :meth:`loop_subscription`) are plain
  rclpy endpoints with the loop QoS; inside a container they also deliver
  in-process through the container's :class:`~rehab_contracts.direct.DirectBus`.
- Session hooks, overridden where a node has them: :meth:`session_done`
  (the plant after its duration), :attr:`linger_s` (keep serving after
  done so reliable readers take the last messages), :meth:`stopping` (asked
  to stop mid-session: the plant stops stepping, so a composed loop goes
  quiet), :meth:`draining` (the recorder empties its queues after a stop),
  :meth:`close` (files), and
  :meth:`on_peer_fault` (a node of the same process failed: the plant
  goes to its safe state).
"""
from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rclpy.node import Node

from rehab_contracts.direct import active_bus
from rehab_contracts.node_main import WALL_CLOCK
from rehab_contracts.qos import LOOP_QOS


class RehabNode(Node):
    linger_s: float = 0.0

    def __init__(self, default_name: str, *, node_name: str | None = None, **kwargs: Any) -> None:
        super().__init__(node_name or default_name, **kwargs)
        self._bus = active_bus()

    # ------------------------------------------------------------ loop topics
    @property
    def composed(self) -> bool:
        """True when this node runs in a container with a direct loop."""
        return self._bus is not None

    def loop_publisher(self, msg_type: Any, topic: str, qos: Any = LOOP_QOS) -> Any:
        pub = self.create_publisher(msg_type, topic, qos)
        return pub if self._bus is None else self._bus.publisher(pub, topic)

    def loop_subscription(self, msg_type: Any, topic: str, callback: Callable[[Any], None], qos: Any = LOOP_QOS,
                          *, dds_callback: Callable[[Any], None] | None = None, observer: bool = False) -> Any:
        """`dds_callback`: when composed and the topic is published in this
        process, what DDS deliveries go to instead (they are then foreign
        traffic or copies of direct ones); None = no DDS subscription then.
        `observer`: the node only watches the loop (the recorder): `callback`
        takes serialized bytes, from DDS or, composed, from the bus after
        the loop's own deliveries (a snapshot taken at publish time)."""
        sub = self.create_subscription(msg_type, topic, callback, qos, raw=observer)
        if self._bus is None:
            return sub
        return self._bus.subscription(self, sub, topic, callback, dds_callback, background=observer)

    # ------------------------------------------------------------ start gate
    def open_when_matched(self, publisher: Any, count: int, on_open: Callable[[], None]) -> None:
        """Hold this node's output until `publisher` has `count` matched
        readers (so no message of a session is lost), then call `on_open`
        once. Sets ``self.gate_open``; checked every 10 ms of wall time
        (sim time stands still while the graph waits)."""
        self.gate_open = count <= 0
        if self.gate_open:
            return
        holder: dict[str, Any] = {}

        def check() -> None:
            if publisher.get_subscription_count() >= count:
                self.gate_open = True
                self.destroy_timer(holder["timer"])
                on_open()

        holder["timer"] = self.create_timer(0.01, check, clock=WALL_CLOCK)

    # ------------------------------------------------------------ session hooks
    def session_done(self) -> bool:
        return False

    def stopping(self) -> None:
        return None

    def draining(self) -> bool:
        return False

    def close(self) -> None:
        return None

    def on_peer_fault(self, reason: str) -> None:
        return None
