"""The CANopen tests import rehab_hw_canopen from its sources too."""
from __future__ import annotations

import sys
from pathlib import Path

_SRC = str(Path(__file__).resolve().parents[2] / "ros_ws" / "src" / "rehab_hw_canopen")
if _SRC not in sys.path:
    sys.path.insert(0, _SRC)
