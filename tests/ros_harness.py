"""The launch-free node-test harness shared by every test directory: nodes
created in this process, added to one executor with helper nodes, driven by
publishing, spun until the expected message arrives or a timeout passes.
(tests/conftest.py puts this directory on sys.path.)"""
from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


class Harness:
    """One executor, the nodes under test and helper nodes; destroyed after."""

    def __init__(self) -> None:
        from rclpy.executors import SingleThreadedExecutor

        self.executor = SingleThreadedExecutor()
        self.nodes = []

    def add(self, node):
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def helper(self, name: str):
        import rclpy

        return self.add(rclpy.create_node(name))

    def spin_until(self, predicate: Callable[[], bool], timeout: float = 10.0) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=0.01)
        return predicate()

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def close(self) -> None:
        for n in self.nodes:
            if hasattr(n, "close"):
                n.close()
            self.executor.remove_node(n)
            n.destroy_node()
        self.executor.shutdown()


def params(**kw):
    """Parameter overrides for a node constructor."""
    from rclpy.parameter import Parameter

    return [Parameter(k, value=v) for k, v in kw.items()]


@pytest.fixture(scope="session", autouse=True)
def ros_context():
    """rclpy's default context for the directory's tests (shared when another
    directory's fixture started it already)."""
    import rclpy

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
