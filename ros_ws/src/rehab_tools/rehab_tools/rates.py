"""Message rate over a sliding window, as ``ros2 topic hz`` prints it (plain Python)."""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

__all__ = ["RateMeter", "RateReport"]


@dataclass(frozen=True)
class RateReport:
    """Rate figures of the arrivals in the window."""

    rate_hz: float
    min_s: float
    max_s: float
    std_s: float
    window: int
    messages: int

    def format(self) -> str:
        return (f"average rate: {self.rate_hz:.3f} Hz\n"
                f"\tmin: {self.min_s:.6f}s max: {self.max_s:.6f}s std dev: {self.std_s:.6f}s "
                f"window: {self.window}")


class RateMeter:
    """Arrival times in, rate out: mean rate = 1 / mean period over the last ``window`` periods."""

    def __init__(self, window: int = 10000) -> None:
        if window < 1:
            raise ValueError("window must be at least 1")
        self._periods: deque[float] = deque(maxlen=window)
        self._last: float | None = None
        self.messages = 0

    def add(self, t_s: float) -> None:
        """One arrival at ``t_s`` (seconds, any monotonic clock)."""
        if self._last is not None:
            self._periods.append(t_s - self._last)
        self._last = t_s
        self.messages += 1

    def report(self) -> RateReport | None:
        """None before two arrivals."""
        n = len(self._periods)
        if n == 0:
            return None
        mean = sum(self._periods) / n
        var = sum((p - mean) ** 2 for p in self._periods) / n
        return RateReport(rate_hz=1.0 / mean if mean > 0 else math.inf, min_s=min(self._periods),
                          max_s=max(self._periods), std_s=math.sqrt(var), window=n + 1, messages=self.messages)
