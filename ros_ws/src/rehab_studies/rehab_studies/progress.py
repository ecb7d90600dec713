"""Progress of a batch on stderr: a bar (done / total, elapsed, estimate left)
and, under ``--json``, one JSON line per finished item.

On a terminal the bar is redrawn in place; otherwise (a log, CI) a line is
written at every tenth of the batch and at its end, so logs stay short. The
JSON lines go to the same stream as the bar: stdout keeps the command's one
JSON object.
"""
from __future__ import annotations

import json
import sys
import time
from typing import Any, TextIO

BAR_WIDTH = 24


def clock(seconds: float) -> str:
    """``m:ss`` (``h:mm:ss`` past an hour)."""
    s = int(round(max(0.0, seconds)))
    h, rest = divmod(s, 3600)
    m, sec = divmod(rest, 60)
    return f"{h}:{m:02d}:{sec:02d}" if h else f"{m}:{sec:02d}"


class Progress:
    """One batch's progress: call :meth:`advance` per finished item."""

    def __init__(self, label: str, total: int, unit: str = "runs", stream: TextIO | None = None,
                 json_lines: bool = False, enabled: bool = True) -> None:
        self.label, self.total, self.unit = label, int(total), unit
        self.stream = stream if stream is not None else sys.stderr
        self.json_lines = json_lines
        self.enabled = enabled
        self.done = 0
        self.t0 = time.monotonic()
        self._tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._last_tenth = -1

    def elapsed_s(self) -> float:
        return time.monotonic() - self.t0

    def estimate_left_s(self) -> float | None:
        """The time left at the rate so far (None before the first item)."""
        if self.done == 0:
            return None
        return self.elapsed_s() / self.done * (self.total - self.done)

    def line(self) -> str:
        frac = self.done / self.total if self.total else 1.0
        filled = int(round(frac * BAR_WIDTH))
        left = self.estimate_left_s()
        return (f"[{self.label}] |{'#' * filled}{'-' * (BAR_WIDTH - filled)}| {self.done}/{self.total} {self.unit}"
                f"  {clock(self.elapsed_s())} elapsed  " + ("~" + clock(left) + " left" if left is not None else
                                                           "estimate after the first"))

    def start(self) -> None:
        if self.enabled and self.total:
            self._draw(force=True)

    def advance(self, n: int = 1, info: dict[str, Any] | None = None) -> None:
        """``n`` more items finished; ``info`` (JSON-able) goes into the JSON line."""
        self.done += n
        if not self.enabled:
            return
        if self.json_lines:
            record = {"event": "done", "batch": self.label, "unit": self.unit, "done": self.done,
                      "total": self.total, "elapsed_s": round(self.elapsed_s(), 3)}
            if info:
                record.update(info)
            self.stream.write(json.dumps(record, default=_plain) + "\n")
        self._draw()

    def close(self) -> None:
        if self.enabled and self._tty and self.total:
            self.stream.write("\n")
            self.stream.flush()

    def _draw(self, force: bool = False) -> None:
        if self._tty:
            self.stream.write("\r" + self.line())
        else:
            tenth = int(10 * self.done / self.total) if self.total else 10
            if not force and tenth == self._last_tenth and self.done != self.total:
                return
            self._last_tenth = tenth
            self.stream.write(self.line() + "\n")
        self.stream.flush()


def _plain(x: Any) -> Any:
    try:
        return float(x)
    except (TypeError, ValueError):
        return str(x)
