"""What the plant does with an effort command before it reaches the motors
(no rclpy): whose it is, which step it answers, whether it is valid.

The checks run in that order, so a command from anyone but the claim holder
never displaces the holder's for the same step, and a command for another
step never counts as this step's answer. Every rejection is counted by kind
(``rejected_foreign``, ``rejected_wrong_step``, ``rejected_invalid`` of
rehab_msgs/SafetyStatus) and none is dropped uncounted.

A command is due only once the state it answers is out: the plant marks
each step's state as published (:meth:`CommandGate.publish`, just before it
goes out), and a command for a later step is a wrong-step rejection even
when its id is the plant's current step (the plant has stepped, the state
not yet sent: a command sent ahead by anyone, taken while the plant drains
its queue, would make it step twice and publish that step never). Where the
transport says when a command was sent (DDS's source timestamp, the
writer's system clock, on this host the plant's own), a command for the
published step that was sent before that state went out is not due either:
it was queued in the plant's reader and is taken only now, after the state.
Nobody but the plant knows a step's state before it is published, so a
command sent ahead can never win a step, whatever order the reader hands
commands over in.

Rejections are counted exactly, each one; what the plant *reports* of them
is digested (:class:`RejectionDigest`): the first few of each kind one by
one, then one summary per kind and period, so a flood of thousands per
second never floods /diagnostics (and never pushes a fault out of the
recorder's queue).

The holder's name and claim id are on the wire, so a process may copy them.
The holder answers each step once; a second command with its identity for a
step already answered means another process uses that identity (or the
commander breaks the one-answer-per-step contract): the verdict says so
(``impersonation``, counted as foreign), and as the plant cannot tell which
of the two was the holder's, it goes to its safe hold.
"""
from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from rehab_hw_sim.core.command_claim import CommandClaim

FOREIGN, WRONG_STEP, INVALID = "foreign", "wrong_step", "invalid"


@dataclass
class Verdict:
    kind: str | None            # None = accepted
    reason: str = ""
    tau: np.ndarray | None = None   # the accepted efforts in the robot's joint order
    impersonation: bool = False     # the holder's identity on a second answer to one step


@dataclass
class CommandGate:
    names: Sequence[str]
    claim: CommandClaim = field(default_factory=CommandClaim)
    rejected: dict[str, int] = field(default_factory=lambda: {FOREIGN: 0, WRONG_STEP: 0, INVALID: 0})
    #: (claim, step) the holder's identity answered lately (a second answer is an impersonation)
    answered: deque = field(default_factory=lambda: deque(maxlen=64))
    #: the last step whose state was published (commands up to it are due); None: not tracked
    published: int | None = None
    #: when that state went out (system clock, ns; the clock of DDS's source timestamps); None: not known
    published_wall_ns: int | None = None

    def __post_init__(self) -> None:
        self.index = {nm: i for i, nm in enumerate(self.names)}
        self._names = list(self.names)
        self._answered_set: set[tuple[int, int]] = set(self.answered)   # the deque's members, for `in`

    @property
    def rejected_total(self) -> int:
        return sum(self.rejected.values())

    def publish(self, step: int, wall_ns: int | None = None) -> None:
        """Step `step`'s state goes out now (at `wall_ns`, ``time.time_ns()``): commands for it are due."""
        self.published = step
        self.published_wall_ns = wall_ns

    def check(self, commander: str, claim: int, step: int, expected_step: int,
              names: Sequence[str], efforts: Sequence[float], sent_ns: int | None = None) -> Verdict:
        """`sent_ns`: when the command was sent (DDS's source timestamp), if the transport says."""
        reason = self.claim.check(commander, claim)
        if reason is not None:
            return self._reject(FOREIGN, reason)
        if (claim, step) in self._answered_set:
            v = self._reject(FOREIGN, f"a second command from '{commander}' (claim {claim}) for step {step}, "
                                      "which it answered already: another process uses its identity "
                                      "(or it answers a step twice)")
            v.impersonation = True
            return v
        if step != expected_step:
            what = "stale" if step < expected_step else "future"
            return self._reject(WRONG_STEP, f"{what} command for step {step} (plant is at step {expected_step})")
        if self.published is not None and step > self.published:
            return self._reject(WRONG_STEP, f"command for step {step} before that step's state was published "
                                            f"(last published: step {self.published}): not due")
        if sent_ns is not None and self.published_wall_ns is not None and sent_ns < self.published_wall_ns:
            return self._reject(WRONG_STEP, f"command for step {step} sent {(self.published_wall_ns - sent_ns) / 1e3:.0f}"
                                            " us before that step's state was published: not due")
        self._remember((claim, step))     # answered, validly or not: the holder answers each step once
        if names == self._names and len(efforts) == len(names) and all(map(math.isfinite, efforts)):
            return Verdict(None, "", np.array(efforts, dtype=float))    # the robot's own order, all finite
        reason = self.invalid(names, efforts)
        if reason is not None:
            return self._reject(INVALID, reason)
        tau = np.empty(len(self.names))
        for nm, e in zip(names, efforts, strict=True):
            tau[self.index[nm]] = e
        return Verdict(None, "", tau)

    def _remember(self, key: tuple[int, int]) -> None:
        a = self.answered
        if a.maxlen is not None and len(a) == a.maxlen:
            self._answered_set.discard(a[0])
        a.append(key)
        self._answered_set.add(key)

    def invalid(self, names: Sequence[str], efforts: Sequence[float]) -> str | None:
        n = len(self.names)
        if len(names) != n or len(efforts) != n:
            return f"command has {len(names)} names and {len(efforts)} efforts, the robot has {n} joints"
        unknown = [nm for nm in names if nm not in self.index]
        if unknown:
            return f"command names unknown joint(s) {unknown}; joints are {list(self.names)}"
        if len(set(names)) != n:
            return f"command names a joint twice: {list(names)}"
        bad = [nm for nm, e in zip(names, efforts, strict=True) if not math.isfinite(e)]
        if bad:
            return f"command has non-finite effort for {bad}"
        return None

    def _reject(self, kind: str, reason: str) -> Verdict:
        self.rejected[kind] += 1
        return Verdict(kind, reason)


@dataclass
class RejectionDigest:
    """What of the counted rejections is reported: the first `first` of each
    kind one by one, then at most one summary per kind every `period_s`."""

    first: int = 5
    period_s: float = 1.0
    seen: dict[str, int] = field(default_factory=dict)
    pending: dict[str, tuple[int, str]] = field(default_factory=dict)   # kind -> (not yet reported, last reason)
    last_summary: float | None = None

    def note(self, kind: str, reason: str) -> bool:
        """Count one rejection; True when it is to be reported on its own now."""
        n = self.seen.get(kind, 0) + 1
        self.seen[kind] = n
        if n <= self.first:
            return True
        count, _ = self.pending.get(kind, (0, ""))
        self.pending[kind] = (count + 1, reason)
        return False

    def due(self, now: float, force: bool = False) -> list[tuple[str, int, str]]:
        """(kind, rejections since the last report, the last one's reason) to
        summarise now: every `period_s` (from the first call), or all at once
        with `force` (the session ends, a fault is about to be reported)."""
        if self.last_summary is None:
            self.last_summary = now
        if not self.pending or (not force and now - self.last_summary < self.period_s):
            return []
        self.last_summary = now
        out = [(kind, n, reason) for kind, (n, reason) in self.pending.items()]
        self.pending.clear()
        return out
