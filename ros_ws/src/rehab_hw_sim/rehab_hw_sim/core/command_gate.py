"""What the plant does with an effort command before it reaches the motors
(no rclpy): whose it is, which step it answers, whether it is valid.

The checks run in that order, so a command from anyone but the claim holder
never displaces the holder's for the same step, and a command for another
step never counts as this step's answer. Every rejection is counted by kind
(``rejected_foreign``, ``rejected_wrong_step``, ``rejected_invalid`` of
rehab_msgs/SafetyStatus) and none is dropped uncounted.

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

    def __post_init__(self) -> None:
        self.index = {nm: i for i, nm in enumerate(self.names)}

    @property
    def rejected_total(self) -> int:
        return sum(self.rejected.values())

    def check(self, commander: str, claim: int, step: int, expected_step: int,
              names: Sequence[str], efforts: Sequence[float]) -> Verdict:
        reason = self.claim.check(commander, claim)
        if reason is not None:
            return self._reject(FOREIGN, reason)
        if (claim, step) in self.answered:
            v = self._reject(FOREIGN, f"a second command from '{commander}' (claim {claim}) for step {step}, "
                                      "which it answered already: another process uses its identity "
                                      "(or it answers a step twice)")
            v.impersonation = True
            return v
        if step != expected_step:
            what = "stale" if step < expected_step else "future"
            return self._reject(WRONG_STEP, f"{what} command for step {step} (plant is at step {expected_step})")
        self.answered.append((claim, step))     # answered, validly or not: the holder answers each step once
        reason = self.invalid(names, efforts)
        if reason is not None:
            return self._reject(INVALID, reason)
        tau = np.empty(len(self.names))
        for nm, e in zip(names, efforts, strict=True):
            tau[self.index[nm]] = e
        return Verdict(None, "", tau)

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
