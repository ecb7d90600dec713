"""Fixtures of the urdf tests; the robots themselves: urdf_robots.py."""
from __future__ import annotations

import pytest

# the launch-free harness's fixtures (ros_context, harness) live in tests/ros_harness.py
from ros_harness import harness, ros_context  # noqa: E402,F401
from urdf_robots import robot_path


@pytest.fixture
def urdf_text():
    return lambda name: robot_path(name).read_text(encoding="utf-8")
