"""HMI test helpers (akdogan2011), imported by the tests of this directory;
named uniquely so that it never clashes with another directory's helpers."""
from __future__ import annotations

import time
from pathlib import Path
from typing import Callable

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

ROOT = Path(__file__).resolve().parents[2]
RULES = ROOT / "ros_ws" / "src" / "rehab_hmi" / "rules" / "akdogan2011.yaml"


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


def subject(tone: int, pid: str = "S2", mass: float = 80.0):
    """The paper's subject: 80 kg, 1.80 m, 0.55 m calf."""
    from rehab_hmi.core.profile import make_profile

    return make_profile(mass_kg=mass, height_m=1.8, age_years=23, muscle_tone=tone, calf_length_m=0.55,
                        patient_id=pid)
