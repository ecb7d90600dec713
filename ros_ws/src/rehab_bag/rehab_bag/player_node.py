"""player: republishes a recorded session on ROS 2 with its original timing.

Each topic of the bag (or those matching ``topics``) is published as the raw
CDR it was recorded as, with the QoS its publishers offered in the recording
(reliable/best effort, transient local for latched topics such as
``/rehab/mode``, ``/rehab/plan``, ``/robot_description``, the recorded
history depth), at the recorded log times scaled by ``rate``. With
``clock_hz`` > 0 it publishes ``/clock`` from the bag's time (and does not
replay a recorded ``/clock``), so nodes with ``use_sim_time`` follow the
recording. Started at ``start_s``, it first publishes the last message of
every latched topic before that point.

A player thread does the timing; the executor serves parameters
(``rate``, ``paused`` and ``loop`` may change at run time, e.g. ``rehab
param set /player rate 2``). When the bag has been played (and every
reliable subscriber has acknowledged it) the node exits, unless ``loop``.
Its own status goes to its log and, unless it is replaying ``/diagnostics``
itself, to ``/diagnostics`` (so a replayed session's diagnostics stay
exactly what was recorded).
"""
from __future__ import annotations

import threading
import time
from typing import Any

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from rehab_bag.playback import (
    PlaybackError,
    QosSpec,
    Schedule,
    adapted_qos,
    latched_before,
    select_topics,
)
from rehab_bag.reader import BagReadError, BagStream
from rehab_contracts.diagnostics import WARN, Diagnostics
from rehab_contracts.messages import message_class
from rehab_contracts.node_main import run_node
from rehab_contracts.params import Param, declare_parameters, parameter_guard
from rehab_contracts.qos import LOOP_QOS
from rehab_contracts.stamps import ns_to_stamp
from rehab_contracts.topics import CLOCK, DIAGNOSTICS

P = Param
PARAMETERS: list[Param] = [
    P("bag_path", "", "bag to play: a rosbag2 directory (MCAP or SQLite) or an .mcap/.db3 file", read_only=True),
    P("rate", 1.0, "playback speed: bag seconds per wall second (may change at run time)", 0.01, 100.0),
    P("loop", False, "start again from start_s at the end (may change at run time)"),
    P("paused", False, "hold playback where it is (may change at run time)"),
    P("topics", ["*"], "topics to play: names or glob patterns ('*' = all)", read_only=True),
    P("exclude", [""], "topics not to play: names or glob patterns", read_only=True),
    P("start_s", 0.0, "start this far into the bag [s]", 0.0, 1e7, read_only=True),
    P("duration_s", 0.0, "play this much bag time from start_s; 0 = to the end [s]", 0.0, 1e7, read_only=True),
    P("clock_hz", 0.0, "publish /clock from the bag's time at this rate (wall) instead of a recorded "
      "/clock; 0 = off [Hz]", 0.0, 10000.0, read_only=True),
    P("wait_subscribers", 0, "before playing, wait until every played topic has this many matched "
      "subscriptions", 0, 1000, read_only=True),
    P("start_timeout_s", 10.0, "play anyway after waiting this long for subscribers [s]", 0.0, 3600.0,
      read_only=True),
    P("ack_timeout_s", 5.0, "at the end, wait this long for reliable subscribers to acknowledge [s]",
      0.0, 600.0, read_only=True),
]

#: sleep granularity of the player thread when nothing is due [s]
_IDLE_S = 0.002


def to_rclpy_qos(spec: QosSpec) -> QoSProfile:
    """The rclpy profile of a :class:`~rehab_bag.playback.QosSpec`."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL if spec.keep_all else HistoryPolicy.KEEP_LAST,
        depth=max(1, spec.depth),
        reliability=ReliabilityPolicy.RELIABLE if spec.reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if spec.transient_local else DurabilityPolicy.VOLATILE,
    )


class PlayerNode(Node):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("player", **kwargs)
        self.p = declare_parameters(self, PARAMETERS)
        if not self.p["bag_path"]:
            raise ValueError("parameter bag_path is empty: give the bag to play (-p bag_path:=<bag>)")
        try:
            self.bag = BagStream(self.p["bag_path"])
        except BagReadError as exc:
            raise ValueError(str(exc)) from exc
        if self.bag.message_count == 0:
            self.bag.close()
            raise ValueError(f"bag {self.p['bag_path']} is empty: it contains no messages")
        try:
            chosen = select_topics(self.bag.topics, self.p["topics"], self.p["exclude"])
        except PlaybackError as exc:
            self.bag.close()
            raise ValueError(str(exc)) from exc
        self.clock_hz = float(self.p["clock_hz"])
        if self.clock_hz > 0 and CLOCK in chosen:
            chosen.remove(CLOCK)  # one time source: ours
        self.diag = None if DIAGNOSTICS in chosen else Diagnostics(self, hardware_id="rehab_bag")
        self.pubs: dict[str, Any] = {}
        self.qos: dict[str, QosSpec] = {}
        for topic in chosen:
            info = self.bag.topics[topic]
            try:
                cls = message_class(info.msgtype)
            except (ImportError, AttributeError, ValueError) as exc:
                self.report(WARN, "skipped topic", f"{topic}: type {info.msgtype} is not installed ({exc})")
                continue
            spec = adapted_qos(info.qos)
            self.qos[topic] = spec
            self.pubs[topic] = self.create_publisher(cls, topic, to_rclpy_qos(spec))
        if not self.pubs:
            self.bag.close()
            raise ValueError(f"bag {self.p['bag_path']}: no topic to play (chosen: {chosen or 'none'})")
        self.clock_pub = None
        if self.clock_hz > 0:
            from rosgraph_msgs.msg import Clock

            self.clock_pub = self.create_publisher(Clock, CLOCK, LOOP_QOS)
            self._clock_cls = Clock
        self.start_ns = self.bag.start_ns + int(self.p["start_s"] * 1e9)
        self.stop_ns = (self.start_ns + int(self.p["duration_s"] * 1e9)) if self.p["duration_s"] > 0 else None
        self.schedule = Schedule(self.start_ns, self.p["rate"])
        if self.p["paused"]:
            self.schedule.pause()
        self.loop = bool(self.p["loop"])
        self.counts: dict[str, int] = {t: 0 for t in self.pubs}
        self.max_lag_s = 0.0
        self.passes = 0
        self.finished = False
        self.error: str | None = None
        self._stop = threading.Event()
        self.add_on_set_parameters_callback(parameter_guard(PARAMETERS, self.on_change))
        for topic, spec in sorted(self.qos.items()):
            self.get_logger().info(f"{topic} ({self.bag.topics[topic].msgtype}): {spec.describe()}")
        self.get_logger().info(
            f"playing {self.p['bag_path']}: {len(self.pubs)} topics, rate {self.schedule.rate:g}"
            f"{', loop' if self.loop else ''}{f', /clock at {self.clock_hz:g} Hz' if self.clock_pub else ''}")
        self._thread = threading.Thread(target=self._run, name="player", daemon=True)
        self._thread.start()

    # -- parameters --------------------------------------------------------
    def on_change(self, changes: dict[str, Any]) -> str | None:
        if "rate" in changes:
            self.schedule.set_rate(float(changes["rate"]))
        if "paused" in changes:
            (self.schedule.pause if changes["paused"] else self.schedule.resume)()
        if "loop" in changes:
            self.loop = bool(changes["loop"])
        return None

    def report(self, level: int, what: str, message: str) -> None:
        if self.diag is not None:
            self.diag.report(level, what, message)
        else:
            (self.get_logger().warning if level >= WARN else self.get_logger().info)(f"{what}: {message}")

    # -- the player thread ---------------------------------------------------
    def _wait_for_subscribers(self) -> None:
        want = int(self.p["wait_subscribers"])
        if want <= 0:
            return
        end = time.monotonic() + float(self.p["start_timeout_s"])
        while not self._stop.is_set():
            short = {t: p.get_subscription_count() for t, p in self.pubs.items() if p.get_subscription_count() < want}
            if not short:
                return
            if time.monotonic() > end:
                self.report(WARN, "start timeout", f"playing without {want} subscriber(s) on "
                            f"{', '.join(sorted(short))}")
                return
            time.sleep(0.01)

    def _sleep_until(self, wall: float) -> None:
        """Sleep until ``wall``, publishing /clock ticks on the way."""
        while not self._stop.is_set():
            now = time.monotonic()
            if self.clock_pub is not None and now >= self._next_tick:
                self._tick()
                continue
            target = wall if self.clock_pub is None else min(wall, self._next_tick)
            if now >= wall:
                return
            time.sleep(min(max(target - now, 0.0), _IDLE_S * 10))

    def _tick(self) -> None:
        ns = self.schedule.bag_now()
        self.clock_pub.publish(self._clock_cls(clock=ns_to_stamp(max(ns, 0))))
        self._next_tick = time.monotonic() + 1.0 / self.clock_hz

    def _play_pass(self, first: bool) -> None:
        topics = list(self.pubs)
        latched = [t for t in topics if self.qos[t].transient_local]
        self.schedule.restart(self.start_ns)
        if first and self.start_ns > self.bag.start_ns and latched:
            for topic, _, raw in latched_before(self.bag, latched, self.start_ns):
                self.pubs[topic].publish(raw)
                self.counts[topic] += 1
        if self.clock_pub is not None:
            self._next_tick = 0.0
            self._tick()
        for topic, log_ns, raw in self.bag.messages(topics, self.start_ns, self.stop_ns):
            if self._stop.is_set():
                return
            while self.schedule.paused and not self._stop.is_set():
                if self.clock_pub is not None and time.monotonic() >= self._next_tick:
                    self._tick()
                time.sleep(_IDLE_S * 5)
            if self._stop.is_set():
                return
            due = self.schedule.wall_of(log_ns)
            now = time.monotonic()
            if due > now:
                self._sleep_until(due)
            else:
                self.max_lag_s = max(self.max_lag_s, now - due)
            self.pubs[topic].publish(raw)
            self.counts[topic] += 1
        self.passes += 1

    def _run(self) -> None:
        t0 = time.monotonic()
        try:
            self._wait_for_subscribers()
            first = True
            while not self._stop.is_set():
                self._play_pass(first)
                first = False
                if not self.loop or self._stop.is_set():
                    break
            timeout = Duration(seconds=float(self.p["ack_timeout_s"]))
            for topic, pub in self.pubs.items():
                if self.qos[topic].reliable and not self._stop.is_set():
                    pub.wait_for_all_acked(timeout)
        except Exception as exc:  # noqa: BLE001 - a corrupt bag fails while playing
            self.error = f"playback failed: {exc}"
            self.get_logger().error(self.error)
        wall = time.monotonic() - t0
        total = sum(self.counts.values())
        whole = self.start_ns == self.bag.start_ns and self.stop_ns is None and self.passes == 1
        expected = sum(self.bag.topics[t].count for t in self.pubs)
        if whole and not self._stop.is_set() and self.error is None and total != expected:
            self.error = f"played {total} of the {expected} messages the bag holds on the played topics"
            self.get_logger().error(self.error)
        self.get_logger().info(
            f"played {total} messages on {sum(1 for n in self.counts.values() if n)} topics in {wall:.2f} s wall "
            f"({self.passes} pass(es)); max lag behind schedule {self.max_lag_s * 1e3:.1f} ms")
        self.finished = True

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=10)
        self.bag.close()


def main(args: list[str] | None = None) -> int:
    code = {"value": 0}

    def on_exit(node: PlayerNode) -> None:
        node.close()
        if node.error:
            code["value"] = 1

    rc = run_node(PlayerNode, args, done=lambda n: n.finished, on_exit=on_exit)
    return rc or code["value"]


if __name__ == "__main__":
    raise SystemExit(main())
