"""The plant's command claim: exactly one commander at a time (no rclpy).

As ros2_control's controller manager grants a command interface to one
controller, the plant grants its effort command to one commander. A claim
has an id that increases with every grant (deterministic: the same session
gives the same ids, so a lockstep bag is the same every run); every command
must carry the holder's name and current id. A second claimant is refused
while the holder is alive; a dead holder's claim can be taken over. Every
refused claim and every command of a non-holder is counted by the plant.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass


@dataclass
class CommandClaim:
    holder: str = ""
    claim: int = 0
    grants: int = 0
    refusals: int = 0

    def request(self, commander: str, alive: Callable[[str], bool]) -> tuple[bool, str]:
        """Grant `commander` the claim, or say why not. `alive(name)`: is
        that node still in the graph (a dead holder's claim is free)."""
        if not commander:
            self.refusals += 1
            return False, "a claim needs the commander's node name"
        if self.holder == commander:
            return True, f"{commander} holds claim {self.claim} already"
        if self.holder and alive(self.holder):
            self.refusals += 1
            return False, f"the command interface is held by '{self.holder}' (claim {self.claim})"
        previous = self.holder
        self.grants += 1
        self.holder, self.claim = commander, self.grants
        return True, f"claim {self.claim} granted to '{commander}'" + (
            f" (taken over from '{previous}', no longer in the graph)" if previous else "")

    def release(self, commander: str) -> tuple[bool, str]:
        if commander != self.holder:
            return False, f"'{commander}' does not hold the claim (holder: '{self.holder or 'nobody'}')"
        self.holder = ""
        return True, f"claim {self.claim} released by '{commander}'"

    def check(self, commander: str, claim: int) -> str | None:
        """Why a command from `commander` with `claim` is not the holder's, or None."""
        if not self.holder:
            return f"command from '{commander or '?'}' while nobody holds the command claim"
        if commander != self.holder:
            return f"command from '{commander or '?'}', but '{self.holder}' holds the command claim"
        if claim != self.claim:
            return f"command from '{commander}' with claim {claim}, the current claim is {self.claim}"
        return None
