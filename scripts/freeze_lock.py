"""Write requirements.lock from the venv: every installed distribution with
its exact version, except the egg-info copies that the ROS 2 wheels bundle
inside themselves (action_msgs, rosidl_parser, ...: not on PyPI on their own).

Run after adding a dependency:  .venv/bin/python scripts/freeze_lock.py
"""
from __future__ import annotations

import importlib.metadata as md
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SKIP = {"pip"}


def main() -> None:
    lines = []
    for dist in md.distributions():
        path = str(getattr(dist, "_path", ""))
        name = dist.metadata["Name"]
        if not name or path.endswith(".egg-info") or name.lower() in SKIP:
            continue
        lines.append(f"{name.lower().replace('_', '-')}=={dist.version}")
    lock = ROOT / "requirements.lock"
    header = "# Exact versions for CPython 3.12 (scripts/bootstrap installs this; regenerate with scripts/freeze_lock.py)\n"
    lock.write_text(header + "\n".join(sorted(set(lines))) + "\n")
    print(f"wrote {lock} ({len(set(lines))} distributions)")


if __name__ == "__main__":
    main()
