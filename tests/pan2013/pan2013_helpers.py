"""Helpers of the pan2013 tests (a module, not conftest, so that its name
cannot clash with tests/nodes/conftest.py)."""
from __future__ import annotations

import time
from pathlib import Path
from typing import Callable

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

ROOT = Path(__file__).resolve().parents[2]
ARM_URDF = ROOT / "ros_ws" / "src" / "rehab_hw_sim" / "urdf" / "pan2013_wam_j3.urdf"


class Harness:
    """One executor, the nodes under test and helper nodes; destroyed after."""

    def __init__(self) -> None:
        self.executor = SingleThreadedExecutor()
        self.nodes = []

    def add(self, node):
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def helper(self, name: str):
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
            self.executor.remove_node(n)
            n.destroy_node()
        self.executor.shutdown()


def params(**kw) -> list[Parameter]:
    return [Parameter(k, value=v) for k, v in kw.items()]
