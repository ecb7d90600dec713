"""Where the built-in robots' URDFs are."""
from __future__ import annotations

import os
from pathlib import Path


def resolve_robot_urdf(robot: str) -> Path:
    """A built-in robot name -> its URDF in this package's share (or source)."""
    p = Path(robot)
    if p.suffix == ".urdf" or os.sep in robot:
        if not p.is_file():
            raise ValueError(f"robot URDF file not found: {robot}")
        return p
    candidates = []
    try:
        from ament_index_python.packages import get_package_share_directory

        candidates.append(Path(get_package_share_directory("rehab_hw_sim")) / "urdf" / f"{robot}.urdf")
    except Exception:  # noqa: BLE001 - not installed: use the source tree
        pass
    candidates.append(Path(__file__).resolve().parents[2] / "urdf" / f"{robot}.urdf")
    for c in candidates:
        if c.is_file():
            return c
    raise ValueError(f"unknown robot '{robot}': no {robot}.urdf in rehab_hw_sim/urdf")
