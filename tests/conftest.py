"""Test-wide setup: import the workspace packages from their sources and
isolate DDS so that two test runs on one machine never hear each other."""
from __future__ import annotations

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "ros_ws" / "src"
# the shared launch-free harness (tests/ros_harness.py)
if str(Path(__file__).resolve().parent) not in sys.path:
    sys.path.insert(0, str(Path(__file__).resolve().parent))
for pkg in ("rehab_contracts", "rehab_control", "rehab_hw_sim", "rehab_hmi", "rehab_bag", "rehab_analysis", "rehab_tools",
            "rehab_studies", "rehab_hw_canopen"):
    p = str(SRC / pkg)
    if p not in sys.path:
        sys.path.insert(0, p)

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
if "ROS_DOMAIN_ID" not in os.environ:
    # A domain id of this run's own, leased like a session's (rehab_tools.isolation):
    # no `rehab up` or other test run on this machine uses it while we hold it.
    from rehab_tools.isolation import DomainLease

    _LEASE = DomainLease().__enter__()
    os.environ["ROS_DOMAIN_ID"] = str(_LEASE.domain_id)
