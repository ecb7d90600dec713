"""HMI tests (akdogan2011): fixtures. Helpers: hmi_helpers.py."""
from __future__ import annotations

import pytest
import rclpy
from hmi_helpers import RULES, Harness


@pytest.fixture(scope="session", autouse=True)
def ros_context():
    started = not rclpy.ok()
    if started:
        rclpy.init()
    yield
    if started:
        rclpy.try_shutdown()


@pytest.fixture
def harness():
    h = Harness()
    yield h
    h.close()


@pytest.fixture(scope="session")
def rules():
    from rehab_hmi.core.rules import load_rules

    return load_rules(RULES)
