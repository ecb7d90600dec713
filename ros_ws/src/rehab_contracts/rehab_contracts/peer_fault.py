"""How the runner tells the plant's process that a node of the session died
(no rclpy).

A killed process leaves the DDS graph only when its participant's lease
runs out (about a second), so the runner, which sees the death at once,
writes what died to the session's peer-fault file (its path in the
environment variable ``REHAB_PEER_FAULT_FILE``, the same for every process
of the session) and then sends ``SIGUSR1`` to the plant's process. The plant
enters its safe hold and records which nodes died, and whether its
commander was among them.
"""
from __future__ import annotations

import os
import signal
from dataclasses import dataclass
from pathlib import Path

PEER_DIED_SIGNAL = signal.SIGUSR1
PEER_FAULT_FILE_ENV = "REHAB_PEER_FAULT_FILE"


@dataclass(frozen=True)
class PeerDeath:
    process: str
    nodes: tuple[str, ...]
    returncode: int

    @property
    def how(self) -> str:
        if self.returncode < 0:
            try:
                return f"killed by {signal.Signals(-self.returncode).name}"
            except ValueError:
                return f"killed by signal {-self.returncode}"
        return f"exited with code {self.returncode}"

    def describe(self) -> str:
        return f"process '{self.process}' (node(s) {', '.join(self.nodes)}) {self.how}"


def write_peer_deaths(path: Path, deaths: list[PeerDeath]) -> None:
    """Append `deaths` to the session's peer-fault file (one line each)."""
    with open(path, "a", encoding="utf-8") as f:
        for d in deaths:
            f.write(f"{d.process}\t{','.join(d.nodes)}\t{d.returncode}\n")


def read_peer_deaths(path: str | None = None) -> list[PeerDeath]:
    """The deaths the runner wrote (none when there is no file: not run by the runner)."""
    path = path if path is not None else os.environ.get(PEER_FAULT_FILE_ENV)
    if not path:
        return []
    try:
        lines = Path(path).read_text(encoding="utf-8").splitlines()
    except OSError:
        return []
    out = []
    for line in lines:
        parts = line.split("\t")
        if len(parts) == 3 and parts[2].lstrip("-").isdigit():
            out.append(PeerDeath(parts[0], tuple(n for n in parts[1].split(",") if n), int(parts[2])))
    return out


def peer_fault_reason(deaths: list[PeerDeath], commander: str) -> str:
    """The plant's safe-hold reason: its commander's death first."""
    if not deaths:
        return "a node of the session died (signalled by the runner)"
    what = "; ".join(d.describe() for d in deaths)
    if commander and any(commander in d.nodes for d in deaths):
        return f"commander '{commander}' died: {what}"
    return f"a node of the session died: {what}"
