"""The base of the stack's nodes: what run_node and the container need of a
node, loop topics from broadcasters, the managed loop's hooks, the start gate.

- A node's name is its class's default, or the one a container gives it
  (``node_name``): one process can hold several nodes, as rclcpp's
  component container does, each with its own name, parameters, topics and
  services.
- Loop topics: :meth:`loop_publisher` is a
  :class:`~rehab_contracts.loop_manager.Broadcaster` (CDR from a fixed
  layout, or a message; alone it is a DDS publisher);
  :meth:`loop_subscription` a DDS subscription alone, and in a managed
  process (:mod:`rehab_contracts.loop_manager`) the numbers come typed
  through the loop instead.
- ``loop_role`` (class attribute): the node's part in a period
  (``hardware``, ``interpolator``, ``evaluator``, ``controller``; the
  ``recorder`` observes). A node with a role implements, for the manager,
  ``loop_ready()`` and ``loop_update(ls)`` (the hardware node
  ``loop_started``, ``loop_read``, ``loop_write``, ``loop_done``,
  ``loop_free_running``, ``loop_abort``, ``loop_report``).
- Managed, every executor callback of the node (subscriptions, services,
  timers, parameters) runs under the loop's lock with its exceptions
  contained (:meth:`LoopManager.guard`): the process never dies of one.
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

from rehab_contracts.broadcaster import Broadcaster
from rehab_contracts.loop_manager import LoopManager, active_manager
from rehab_contracts.node_main import WALL_CLOCK
from rehab_contracts.qos import LOOP_QOS


class RehabNode(Node):
    linger_s: float = 0.0
    loop_role: str | None = None

    def __init__(self, default_name: str, *, node_name: str | None = None, **kwargs: Any) -> None:
        self._manager: LoopManager | None = active_manager()   # before Node's services are made: they are guarded
        super().__init__(node_name or default_name, **kwargs)
        if self._manager is not None and self.loop_role is not None:
            self._manager.register(self.loop_role, self)

    # ------------------------------------------------------------ managed loop
    @property
    def composed(self) -> bool:
        """True when this node's loop is run by a loop manager (a container
        holding the whole loop)."""
        return self._manager is not None

    @property
    def manager(self) -> LoopManager | None:
        return self._manager

    def create_subscription(self, msg_type, topic, callback, qos_profile, **kwargs):  # noqa: ANN001, ANN201
        if self._manager is not None:
            callback = self._manager.guard(self, callback)
        return super().create_subscription(msg_type, topic, callback, qos_profile, **kwargs)

    def create_service(self, srv_type, srv_name, callback, **kwargs):  # noqa: ANN001, ANN201
        if self._manager is not None:
            callback = self._manager.guard(self, callback, service=True)
        return super().create_service(srv_type, srv_name, callback, **kwargs)

    def create_timer(self, timer_period_sec, callback, *args, **kwargs):  # noqa: ANN001, ANN201
        if self._manager is not None and callback is not None:
            callback = self._manager.guard(self, callback)
        return super().create_timer(timer_period_sec, callback, *args, **kwargs)

    def add_on_set_parameters_callback(self, callback):  # noqa: ANN001, ANN201
        if self._manager is not None:
            callback = self._manager.guard(self, callback)
        return super().add_on_set_parameters_callback(callback)

    # ------------------------------------------------------------ loop topics
    def loop_publisher(self, msg_type: Any, topic: str, qos: Any = LOOP_QOS, rate_hz: float = 0.0,
                       typed: bool = True) -> Broadcaster:
        """`rate_hz` > 0: managed, DDS readers outside the process get the
        topic at this rate (the recorder every message). `typed` False: a
        low-rate topic whose messages the process's loop nodes get as
        messages (the plant's safety status)."""
        return Broadcaster(self, msg_type, topic, qos, self._manager, rate_hz, typed)

    def loop_subscription(self, msg_type: Any, topic: str, callback: Callable[[Any], None], qos: Any = LOOP_QOS,
                          *, dds_callback: Callable[[Any], None] | None = None, observer: bool = False) -> Any:
        """`dds_callback`: when managed and the topic is published in this
        process, what DDS deliveries go to instead (they are then foreign
        traffic or copies of the loop's own); None = no DDS subscription then.
        `observer`: the node only watches the loop (the recorder): `callback`
        takes serialized bytes, from DDS or, managed, from the broadcaster."""
        sub = self.create_subscription(msg_type, topic, callback, qos, raw=observer)
        if self._manager is None:
            return sub
        if dds_callback is not None:
            dds_callback = self._manager.guard(self, dds_callback)
        return self._manager.subscription(self, sub, topic, callback, dds_callback, observer)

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
