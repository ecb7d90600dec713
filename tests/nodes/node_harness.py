"""Launch-free node test helpers (imported by the tests of this directory;
named uniquely so that it never clashes with another directory's helpers)."""
from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
LEG_URDF = ROOT / "ros_ws" / "src" / "rehab_hw_sim" / "urdf" / "zhang2011_leg.urdf"


from ros_harness import Harness, params  # noqa: E402,F401 - re-exported for this directory's tests

