"""The public robot descriptions the urdf tests use: example-robot-data (pinned
in requirements.lock; its URDFs are installed under the Python environment's
share), plus variants of them written at test time. (Named uniquely: another
directory's helpers never shadow it.)"""
from __future__ import annotations

import re
from pathlib import Path

from rehab_contracts.urdf_description import find_package, package_dirs

ROBOTS = {
    "twodofs": "asr_twodof_description/urdf/TwoDofs.urdf",          # 2.1 kg, limits +-3.14, 30 N m, 1 rad/s
    "double_pendulum": "double_pendulum_description/urdf/double_pendulum.urdf",    # limits 0/0, effort 0
    "double_pendulum_continuous": "double_pendulum_description/urdf/double_pendulum_continuous.urdf",
    "ur5": "ur_description/urdf/ur5_robot.urdf",                    # 21 kg, 6 revolute
    "panda": "panda_description/urdf/panda.urdf",                   # 7 revolute + a finger and its mimic
}


def erd_root() -> Path:
    base = find_package("example-robot-data", package_dirs())
    if base is None:
        raise RuntimeError("example-robot-data is not installed (requirements.lock pins it: run scripts/bootstrap)")
    return base / "robots"


def robot_path(name: str) -> Path:
    return erd_root() / ROBOTS[name]


def robot_uri(name: str) -> str:
    return "package://example-robot-data/robots/" + ROBOTS[name]


def without(xml: str, pattern: str) -> str:
    """`xml` with every match of the regular expression `pattern` removed (checked to match)."""
    out, n = re.subn(pattern, "", xml, flags=re.S)
    assert n, f"{pattern!r} does not occur"
    return out
