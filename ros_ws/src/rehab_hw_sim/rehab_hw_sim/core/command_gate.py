"""What the plant does with an effort command before it reaches the motors
(no rclpy): whose it is, which step it answers, whether it is valid.

The checks run in that order, so a command from anyone but the claim holder
never displaces the holder's for the same step, and a command for another
step never counts as this step's answer. Every rejection is counted by kind
(``rejected_foreign``, ``rejected_wrong_step``, ``rejected_invalid`` of
rehab_msgs/SafetyStatus) and none is dropped uncounted.
"""
from __future__ import annotations

import math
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


@dataclass
class CommandGate:
    names: Sequence[str]
    claim: CommandClaim = field(default_factory=CommandClaim)
    rejected: dict[str, int] = field(default_factory=lambda: {FOREIGN: 0, WRONG_STEP: 0, INVALID: 0})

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
        if step != expected_step:
            what = "stale" if step < expected_step else "future"
            return self._reject(WRONG_STEP, f"{what} command for step {step} (plant is at step {expected_step})")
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
