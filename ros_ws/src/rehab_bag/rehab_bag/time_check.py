"""Which time a topic's messages are placed at (header stamp or log time), and how it runs."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["TimeCheck"]


@dataclass
class TimeCheck:
    """Which time a topic's messages are placed at, and how that time runs.

    The header stamps where they are set; otherwise the log (receive) time.
    Decided on the topic's first chunk: log time if its stamps are zero (a
    driver that does not stamp; only the first may be 0, the start of a
    simulation's time) or all one value. Stamps that are set but go back
    or repeat are used (sorted, as the analysis sorts every stream) and
    counted: steps back and repeated times are counted over the whole
    stream, in the time used, in reading (log-time) order.
    """

    topic: str
    log_time: bool
    #: why the log time is used ('' for header stamps)
    reason: str = ""
    backwards: int = 0
    duplicates: int = 0
    messages: int = 0
    _last: int | None = None

    @classmethod
    def first(cls, topic: str, stamps: NDArray[np.int64]) -> TimeCheck:
        n = int(stamps.size)
        zero = int((stamps == 0).sum())
        if zero == n:
            return cls(topic, True, f"all {n} header stamps are zero" if n > 1 else "its header stamp is zero")
        if (stamps[1:] == 0).any():  # a first stamp of 0 is the start of simulated time
            return cls(topic, True, f"{zero} of the first {n} header stamps are zero")
        if n > 1 and (stamps == stamps[0]).all():
            return cls(topic, True, f"all {n} header stamps are the same")
        return cls(topic, False)

    def add(self, t: NDArray[np.int64]) -> None:
        if t.size == 0:
            return
        seq = t if self._last is None else np.concatenate(([self._last], t))
        d = np.diff(seq)
        self.backwards += int((d < 0).sum())
        self.duplicates += int((d == 0).sum())
        self.messages += int(t.size)
        self._last = int(t[-1])

    @property
    def source(self) -> str:
        return f"log time ({self.reason})" if self.log_time else "header stamp"

    def problems(self) -> str | None:
        """One sentence on steps back and repeated times (None if there are none)."""
        parts = []
        if self.backwards:
            parts.append(f"goes back {self.backwards} time(s)")
        if self.duplicates:
            parts.append(f"repeats {self.duplicates} time(s)")
        if not parts:
            return None
        what = "log time" if self.log_time else "header stamp"
        return f"the {what} of {self.topic} {' and '.join(parts)} over {self.messages} messages"
