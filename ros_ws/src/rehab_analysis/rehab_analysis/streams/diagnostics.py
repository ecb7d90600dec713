"""``/diagnostics``: counts by level, and each status name's count, worst level and last message."""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, TypedDict

__all__ = ["DIAG_ERROR", "DIAG_WARN", "DiagnosticName", "DiagnosticsResult", "DiagnosticsStats", "DiagnosticsSummary"]

#: diagnostic_msgs/DiagnosticStatus levels
DIAG_WARN = 1
DIAG_ERROR = 2


class DiagnosticName(TypedDict):
    """One status name: worst level, count, first time [s] from the analysis origin, last message."""

    name: str
    level: int
    count: int
    first_s: float
    message: str


class DiagnosticsSummary(TypedDict):
    """:class:`DiagnosticsResult` as JSON."""

    messages: int
    errors: int
    warnings: int
    by_name: list[DiagnosticName]


@dataclass(frozen=True)
class DiagnosticsResult:
    messages: int
    errors: int
    warnings: int
    #: worst level first
    by_name: list[DiagnosticName]

    def to_dict(self) -> DiagnosticsSummary:
        return {"messages": self.messages, "errors": self.errors, "warnings": self.warnings,
                "by_name": self.by_name}


class DiagnosticsStats:
    """At most ``max_names`` status names are kept (their statuses still count)."""

    def __init__(self, max_names: int = 200) -> None:
        self.max_names = max_names
        self.n = 0
        self.errors = 0
        self.warnings = 0
        self.by_name: dict[str, dict[str, Any]] = {}

    def add(self, items: Sequence[tuple[int, int, str, str]]) -> None:
        """DiagnosticStatus entries: (stamp [ns], level, name, message)."""
        for ns, level, name, message in items:
            self.n += 1
            if level == DIAG_ERROR:
                self.errors += 1
            elif level == DIAG_WARN:
                self.warnings += 1
            d = self.by_name.get(name)
            if d is None:
                if len(self.by_name) >= self.max_names:
                    continue
                d = self.by_name[name] = {"name": name, "level": level, "count": 0,
                                          "first_ns": int(ns), "message": message}
            d["count"] += 1
            d["level"] = max(d["level"], level)
            d["message"] = message

    def result(self, origin_ns: int) -> DiagnosticsResult:
        items = sorted(self.by_name.values(), key=lambda d: (-d["level"], d["first_ns"]))
        return DiagnosticsResult(self.n, self.errors, self.warnings,
                                 [{"name": d["name"], "level": d["level"], "count": d["count"],
                                   "first_s": (d["first_ns"] - origin_ns) * 1e-9, "message": d["message"]}
                                  for d in items])
