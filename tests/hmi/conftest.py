"""HMI tests (akdogan2011): fixtures. Helpers: hmi_helpers.py."""
from __future__ import annotations

import pytest
from hmi_helpers import RULES

# the launch-free harness's fixtures (ros_context, harness) live in tests/ros_harness.py
from ros_harness import harness, ros_context  # noqa: E402,F401


@pytest.fixture(scope="session")
def rules():
    from rehab_hmi.core.rules import load_rules

    return load_rules(RULES)
