"""Fixtures of the pan2013 tests: a ROS context and the launch-free harness
(as tests/nodes/conftest.py: nodes created in this process, added to one
executor with helper nodes, driven by publishing, spun until the expected
message arrives or a timeout passes)."""
from __future__ import annotations

import pytest
import rclpy

from pan2013_helpers import Harness


@pytest.fixture(scope="session", autouse=True)
def ros_context():
    owner = not rclpy.ok()
    if owner:
        rclpy.init()
    yield
    if owner:
        rclpy.try_shutdown()


@pytest.fixture
def harness():
    h = Harness()
    yield h
    h.close()
