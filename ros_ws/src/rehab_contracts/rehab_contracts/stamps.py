"""Stamps and step ids: step k of a plant running at period dt has stamp
k * dt, and every message that closes the loop carries the step it answers."""
from __future__ import annotations

from builtin_interfaces.msg import Time as TimeMsg


def stamp_to_ns(stamp: TimeMsg) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def ns_to_stamp(ns: int) -> TimeMsg:
    return TimeMsg(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def period_ns(rate_hz: float) -> int:
    return int(round(1e9 / rate_hz))


def step_of(stamp: TimeMsg, rate_hz: float) -> int:
    """Step id of a plant stamp (the plant stamps step k with k * period)."""
    return int(round(stamp_to_ns(stamp) / period_ns(rate_hz)))
