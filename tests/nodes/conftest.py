"""Launch-free node tests: nodes are created in this process, added to one
executor with helper nodes, driven by publishing, and spun until the
expected message arrives or a timeout passes. Helpers: node_harness.py."""
from __future__ import annotations

import pytest
import rclpy
from node_harness import Harness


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
