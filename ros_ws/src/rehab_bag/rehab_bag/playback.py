"""Bag playback without rclpy: which topics, with which QoS, when.

The player node (:mod:`rehab_bag.player_node`) is a thin wrapper around
these: :func:`select_topics` picks the topics to play (glob patterns),
:func:`adapted_qos` derives the QoS to publish each with from the profiles
the bag recorded (as ``ros2 bag play`` does), :class:`Schedule` maps bag time
to wall time at a rate that may change or pause at run time, and
:func:`latched_before` finds the last message of each latched topic before
a start offset, so a player started mid-session still hands late joiners the
mode, plan and robot description in force.
"""
from __future__ import annotations

import fnmatch
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

__all__ = [
    "PlaybackError",
    "QosSpec",
    "Schedule",
    "adapted_qos",
    "latched_before",
    "select_topics",
]

#: depth for topics whose bag records no QoS (rclpy's default)
DEFAULT_DEPTH = 10


class PlaybackError(ValueError):
    """The bag or the playback options cannot be used."""


@dataclass(frozen=True)
class QosSpec:
    """The QoS to publish a topic with (rclpy-free; the node converts it)."""

    reliable: bool = True
    transient_local: bool = False
    depth: int = DEFAULT_DEPTH
    keep_all: bool = False

    def describe(self) -> str:
        hist = "keep all" if self.keep_all else f"keep last {self.depth}"
        return (f"{'reliable' if self.reliable else 'best effort'}, "
                f"{'transient local' if self.transient_local else 'volatile'}, {hist}")


def _enum_name(value: Any) -> str:
    return str(getattr(value, "name", value)).lower()


def adapted_qos(offered: Sequence[Any]) -> QosSpec:
    """The QoS to play a topic with, from the profiles its publishers offered.

    As ``ros2 bag play`` adapts them: reliable if every recorded publisher
    was reliable, transient local (latched) if every one was, and the
    deepest history any of them kept. A bag without QoS metadata plays
    reliable, volatile, keep last 10.

    Args:
        offered: rosbags ``Qos`` tuples (or anything with ``history``,
            ``depth``, ``reliability``, ``durability`` attributes whose
            enum names or ints follow rosbag2: reliability 1 reliable /
            2 best effort, durability 1 transient local / 2 volatile,
            history 1 keep last / 2 keep all).
    """
    if not offered:
        return QosSpec()
    rel = [_enum_name(q.reliability) for q in offered]
    dur = [_enum_name(q.durability) for q in offered]
    hist = [_enum_name(q.history) for q in offered]
    reliable = all(r in ("reliable", "1") for r in rel)
    latched = all(d in ("transient_local", "1") for d in dur)
    keep_all = any(h in ("keep_all", "2") for h in hist)
    depth = max([int(q.depth) for q in offered] + [1])
    return QosSpec(reliable=reliable, transient_local=latched, depth=depth, keep_all=keep_all)


def select_topics(available: Iterable[str], patterns: Sequence[str], exclude: Sequence[str] = ()) -> list[str]:
    """The topics of ``available`` matching any of ``patterns`` (globs; '*' = all) and none of ``exclude``.

    Raises:
        PlaybackError: a pattern without glob characters names no topic of
            the bag (a typo should not silently play nothing).
    """
    available = sorted(available)
    pats = [p for p in patterns if p] or ["*"]
    unknown = [p for p in pats if not any(c in p for c in "*?[") and p not in available]
    if unknown:
        raise PlaybackError(f"topic(s) {', '.join(unknown)} not in the bag; its topics: {', '.join(available)}")
    chosen = [t for t in available if any(fnmatch.fnmatchcase(t, p) for p in pats)]
    return [t for t in chosen if not any(fnmatch.fnmatchcase(t, p) for p in exclude if p)]


class Schedule:
    """Bag time → wall time at ``rate``, re-anchored when the rate changes or on pause.

    ``wall_of(bag_ns)`` is when (``time.monotonic()`` seconds) a message
    logged at ``bag_ns`` is due. Pausing freezes bag time; resuming goes on
    from where it stood.
    """

    def __init__(self, bag_start_ns: int, rate: float = 1.0, clock: Callable[[], float] = time.monotonic) -> None:
        if not rate > 0:
            raise PlaybackError(f"rate must be positive, got {rate}")
        self._clock = clock
        self.rate = float(rate)
        self.paused = False
        self._bag0 = int(bag_start_ns)
        self._wall0 = clock()

    def restart(self, bag_start_ns: int) -> None:
        """Bag time ``bag_start_ns`` is now (a new loop pass)."""
        self._bag0 = int(bag_start_ns)
        self._wall0 = self._clock()

    def bag_now(self) -> int:
        """The bag time that is due now [ns]."""
        if self.paused:
            return self._bag0
        return self._bag0 + int((self._clock() - self._wall0) * self.rate * 1e9)

    def wall_of(self, bag_ns: int) -> float:
        return self._wall0 + (bag_ns - self._bag0) * 1e-9 / self.rate

    def set_rate(self, rate: float) -> None:
        if not rate > 0:
            raise PlaybackError(f"rate must be positive, got {rate}")
        now_bag = self.bag_now()
        self.rate = float(rate)
        self._bag0, self._wall0 = now_bag, self._clock()

    def pause(self) -> None:
        if not self.paused:
            self._bag0 = self.bag_now()
            self.paused = True

    def resume(self) -> None:
        if self.paused:
            self.paused = False
            self._wall0 = self._clock()


def latched_before(bag: Any, topics: Sequence[str], before_ns: int) -> list[tuple[str, int, bytes]]:
    """The last message of each of ``topics`` of a :class:`~rehab_bag.reader.BagStream` logged
    before ``before_ns``, in log-time order."""
    last: dict[str, tuple[str, int, bytes]] = {}
    for item in bag.messages(topics, None, before_ns) if topics else ():
        last[item[0]] = item
    return sorted(last.values(), key=lambda m: m[1])
