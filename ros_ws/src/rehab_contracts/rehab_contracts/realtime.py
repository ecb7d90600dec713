"""What a realtime loop takes on this machine: a period kept by the loop
itself, not by an executor's timer, and the process set up for it.

- :class:`Ticker` sleeps to each deadline and busy-waits the last stretch
  (``spin_s``), so a period starts within microseconds of its due time; it
  says how late each period started, and skips (and counts) periods that
  are past entirely rather than bunching them.
- :func:`prepare_process` does what is permitted here: timer slack 1 ns
  (the kernel's default 50 µs makes every sleep that much late), SCHED_FIFO
  (else a lower nice value), the garbage collector's existing objects
  frozen (a full collection no longer walks them) and its young-generation
  threshold raised. It returns what it did, for the log.
"""
from __future__ import annotations

import ctypes
import gc
import os
import time
from dataclasses import dataclass

PR_SET_TIMERSLACK = 29


def prepare_process(priority: int = 20) -> list[str]:
    done = []
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(PR_SET_TIMERSLACK, 1, 0, 0, 0) == 0:
            done.append("timer slack 1 ns")
    except (OSError, AttributeError):
        pass
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        done.append(f"SCHED_FIFO {priority}")
    except (OSError, AttributeError, PermissionError):
        try:
            os.nice(-10)
            done.append("nice -10")
        except OSError:
            done.append("default scheduling (no permission for SCHED_FIFO or nice)")
    gc.collect()
    gc.freeze()
    gc.set_threshold(50_000, 50, 100)
    done.append("gc frozen, gen0 threshold 50000")
    return done


@dataclass
class Ticker:
    period_ns: int
    spin_s: float = 0.0002
    late_tolerance_ns: int = 0     # a period that starts later than this is late (0 = a fifth of the period)
    next_ns: int = 0
    periods: int = 0
    late: int = 0
    skipped: int = 0
    worst_late_ns: int = 0
    started_ns: int = 0            # when start() was called (monotonic): period 1 is due one period later

    def __post_init__(self) -> None:
        if self.late_tolerance_ns <= 0:
            self.late_tolerance_ns = self.period_ns // 5

    def start(self) -> None:
        self.started_ns = time.monotonic_ns()
        self.next_ns = self.started_ns + self.period_ns

    def remaining_s(self) -> float:
        return (self.next_ns - time.monotonic_ns()) * 1e-9

    def wait(self) -> int:
        """Sleep until the next period is due; return how late it starts [ns]."""
        spin_ns = int(self.spin_s * 1e9)
        now = time.monotonic_ns()
        if self.next_ns - now > spin_ns:
            time.sleep((self.next_ns - now - spin_ns) * 1e-9)
        while time.monotonic_ns() < self.next_ns:
            pass
        return self.begin()

    def begin(self) -> int:
        """The due period starts now: its lateness; periods already past are skipped."""
        now = time.monotonic_ns()
        late = now - self.next_ns
        if late >= self.period_ns:
            missed = late // self.period_ns
            self.skipped += missed
            self.next_ns += missed * self.period_ns
            late = now - self.next_ns
        self.periods += 1
        if late > self.late_tolerance_ns:
            self.late += 1
        self.worst_late_ns = max(self.worst_late_ns, late)
        self.next_ns += self.period_ns
        return late
