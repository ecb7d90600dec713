"""Fixtures of the pan2013 tests: a ROS context and the launch-free harness
(as tests/nodes/conftest.py: nodes created in this process, added to one
executor with helper nodes, driven by publishing, spun until the expected
message arrives or a timeout passes)."""
from __future__ import annotations

# the launch-free harness's fixtures (ros_context, harness) live in tests/ros_harness.py
from ros_harness import harness, ros_context  # noqa: E402,F401
