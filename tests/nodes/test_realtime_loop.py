"""A realtime node's own loop (rehab_contracts.node_main._realtime_loop): its
executor — the e-stop and reset services — gets a turn at least every
EXECUTOR_AT_LEAST periods even when no period has time left (an overrun
loop once served an e-stop only at the session's end, 5.5 s late)."""
from __future__ import annotations

import logging
import time

from rehab_contracts.node_main import EXECUTOR_AT_LEAST, _realtime_loop

PERIOD_NS = 1_000_000


class CountingExecutor:
    def __init__(self) -> None:
        self.turns = 0

    def spin_once(self, timeout_sec: float = 0.0) -> None:
        self.turns += 1


class FakeNode:
    def get_logger(self) -> logging.Logger:
        return logging.getLogger("realtime-loop-test")


def run(periods: int, tick_ns: int) -> tuple[int, int]:
    """`periods` ticks, each busy for `tick_ns`; (ticks run, executor turns)."""
    ticks = {"n": 0}

    def tick(late_ns: int) -> None:
        ticks["n"] += 1
        end = time.perf_counter_ns() + tick_ns
        while time.perf_counter_ns() < end:
            pass

    ex = CountingExecutor()
    _realtime_loop([FakeNode()], ex, (PERIOD_NS, tick), lambda: ticks["n"] < periods)
    return ticks["n"], ex.turns


def test_an_overrun_loop_still_gives_the_executor_its_turns():
    n, turns = run(200, 3 * PERIOD_NS)           # every period's work takes three periods: never time left
    assert n == 200
    assert turns >= n // EXECUTOR_AT_LEAST - 1, (n, turns)


def test_a_loop_with_time_left_serves_the_executor_in_it():
    n, turns = run(100, 0)                        # nothing to do: a turn in (nearly) every period
    assert n == 100 and turns > n // EXECUTOR_AT_LEAST
