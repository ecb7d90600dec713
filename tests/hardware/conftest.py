"""The hardware contract's conformance tests (docs/hardware.md)."""
from __future__ import annotations

# the launch-free harness's fixtures (ros_context, harness) live in tests/ros_harness.py
from ros_harness import harness, ros_context  # noqa: E402,F401
