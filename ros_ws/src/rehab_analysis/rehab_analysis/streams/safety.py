"""``/rehab/safety``: counters per source, state changes as events, e-stops and safe holds.

The counters of a SafetyStatus are cumulative: a source's figure is the
largest it reported. An event is a change of a source's state (the first
status counts only if it is not OK); at most ``max_events`` are kept, the
rest counted in ``events_dropped``.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, TypedDict

from rehab_contracts.codes import SAFETY_STATES

__all__ = ["COUNTERS", "SafetyEvent", "SafetyResult", "SafetySource", "SafetyStats", "SafetySummary"]

COUNTERS = ("deadline_misses", "lockstep_timeouts", "rejected_commands", "saturations")


@dataclass
class _Source:
    messages: int = 0
    state: int | None = None
    counters: dict[str, int] = field(default_factory=dict)
    saturated_joints: set[str] = field(default_factory=set)


class SafetyEvent(TypedDict):
    """A change of a source's state; ``t_s`` from the analysis origin."""

    source: str
    state: str
    reason: str
    latched: bool
    t_s: float


class SafetySource(TypedDict):
    """One source's messages, final state, largest counters and saturated joints."""

    messages: int
    final_state: str
    deadline_misses: int
    lockstep_timeouts: int
    rejected_commands: int
    saturations: int
    saturated_joints: list[str]


class SafetySummary(TypedDict):
    """:class:`SafetyResult` as JSON: the COUNTERS summed over the sources at the top level."""

    messages: int
    deadline_misses: int
    lockstep_timeouts: int
    rejected_commands: int
    saturations: int
    sources: dict[str, SafetySource]
    events: list[SafetyEvent]
    events_dropped: int
    estops: int
    safe_holds: int


@dataclass(frozen=True)
class SafetyResult:
    messages: int
    #: COUNTERS summed over the sources
    totals: dict[str, int]
    sources: dict[str, SafetySource]
    events: list[SafetyEvent]
    events_dropped: int
    estops: int
    safe_holds: int

    def to_dict(self) -> SafetySummary:
        t = self.totals
        return {"messages": self.messages, "deadline_misses": t["deadline_misses"],
                "lockstep_timeouts": t["lockstep_timeouts"], "rejected_commands": t["rejected_commands"],
                "saturations": t["saturations"], "sources": self.sources, "events": self.events,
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
        events: list[SafetyEvent] = [
            {"source": e["source"], "state": e["state"], "reason": e["reason"], "latched": e["latched"],
             "t_s": (e["stamp_ns"] - origin_ns) * 1e-9} for e in self.events]
        sources: dict[str, SafetySource] = {
            name: {"messages": s.messages,
                   "final_state": SAFETY_STATES.get(s.state, str(s.state)) if s.state is not None else "",
                   "deadline_misses": s.counters.get("deadline_misses", 0),
                   "lockstep_timeouts": s.counters.get("lockstep_timeouts", 0),
                   "rejected_commands": s.counters.get("rejected_commands", 0),
                   "saturations": s.counters.get("saturations", 0),
                   "saturated_joints": sorted(s.saturated_joints)}
            for name, s in sorted(self.sources.items())}
        return SafetyResult(self.n, totals, sources, events, self.events_dropped,
                            sum(1 for e in events if e["state"] == "estop"),
                            sum(1 for e in events if e["state"] == "safe_hold"))
