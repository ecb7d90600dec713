"""Launch-free node tests: nodes are created in this process, added to one
executor with helper nodes, driven by publishing, and spun until the
expected message arrives or a timeout passes. Helpers: node_harness.py."""
from __future__ import annotations

# the launch-free harness's fixtures (ros_context, harness) live in tests/ros_harness.py
from ros_harness import harness, ros_context  # noqa: E402,F401
