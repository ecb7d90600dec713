"""Helpers of the pan2013 tests (a module, not conftest, so that its name
cannot clash with tests/nodes/conftest.py)."""
from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
ARM_URDF = ROOT / "ros_ws" / "src" / "rehab_hw_sim" / "urdf" / "pan2013_wam_j3.urdf"


from ros_harness import Harness, params  # noqa: E402,F401 - re-exported for this directory's tests

