"""``/rehab/safety``: counters per source, state changes as events, e-stops and safe holds.

The counters of a SafetyStatus are cumulative: a source's figure is the
largest it reported. An event is a change of a source's state (the first
status counts only if it is not OK); at most ``max_events`` are kept, the
rest counted in ``events_dropped``.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from rehab_contracts.codes import SAFETY_STATES

__all__ = ["COUNTERS", "SafetyResult", "SafetyStats"]

COUNTERS = ("deadline_misses", "lockstep_timeouts", "rejected_commands", "saturations")


@dataclass
class _Source:
    messages: int = 0
    state: int | None = None
    counters: dict[str, int] = field(default_factory=dict)
    saturated_joints: set[str] = field(default_factory=set)


@dataclass(frozen=True)
class SafetyResult:
    messages: int
    #: COUNTERS summed over the sources
    totals: dict[str, int]
    #: per source: messages, final_state, COUNTERS, saturated_joints
    sources: dict[str, dict[str, Any]]
    #: source, state, reason, latched, t_s (from the analysis origin)
    events: list[dict[str, Any]]
    events_dropped: int
    estops: int
    safe_holds: int

    def to_dict(self) -> dict[str, Any]:
        return {"messages": self.messages, **self.totals, "sources": self.sources, "events": self.events,
                "events_dropped": self.events_dropped, "estops": self.estops, "safe_holds": self.safe_holds}


class SafetyStats:
    def __init__(self, max_events: int = 1000) -> None:
        self.max_events = max_events
        self.n = 0
        self.sources: dict[str, _Source] = {}
        self.events: list[dict[str, Any]] = []
        self.events_dropped = 0

    def add(self, ns: int, source: str, state: int, reason: str, latched: bool,
            counters: dict[str, int], saturated_joints: Sequence[str] = ()) -> None:
        """One SafetyStatus: its stamp [ns], source, state, reason and cumulative counters."""
        self.n += 1
        src = self.sources.setdefault(source, _Source())
        src.messages += 1
        for k, v in counters.items():
            src.counters[k] = max(int(v), src.counters.get(k, 0))
        src.saturated_joints.update(saturated_joints)
        if src.state != state:
            if src.state is not None or state != 0:
                event = {"stamp_ns": int(ns), "source": source,
                         "state": SAFETY_STATES.get(state, str(state)), "reason": reason, "latched": bool(latched)}
                if len(self.events) < self.max_events:
                    self.events.append(event)
                else:
                    self.events_dropped += 1
            src.state = state

    def result(self, origin_ns: int) -> SafetyResult | None:
        """Event times from ``origin_ns``; None without messages."""
        if not self.n:
            return None
        totals = {k: sum(s.counters.get(k, 0) for s in self.sources.values()) for k in COUNTERS}
        events = []
        for e in self.events:
            item = {k: v for k, v in e.items() if k != "stamp_ns"}
            item["t_s"] = (e["stamp_ns"] - origin_ns) * 1e-9
            events.append(item)
        sources = {name: {"messages": s.messages,
                          "final_state": SAFETY_STATES.get(s.state, str(s.state)),
                          **{k: s.counters.get(k, 0) for k in COUNTERS},
                          "saturated_joints": sorted(s.saturated_joints)}
                   for name, s in sorted(self.sources.items())}
        return SafetyResult(self.n, totals, sources, events, self.events_dropped,
                            sum(1 for e in events if e["state"] == "estop"),
                            sum(1 for e in events if e["state"] == "safe_hold"))
