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

    def claim_server(self, name: str = "claim_server"):
        """A stand-in for the plant's /rehab/claim_command (the plant's own
        CommandClaim), for node tests that have a commander but no plant."""
        from rehab_contracts.topics import CLAIM_SERVICE
        from rehab_hw_sim.core.command_claim import CommandClaim
        from rehab_msgs.srv import ClaimCommand

        node = self.helper(name)
        node.claim = CommandClaim()

        def on_claim(req, res):
            ok, msg = (node.claim.release(req.commander) if req.release
                       else node.claim.request(req.commander, lambda _name: True))
            res.granted, res.claim, res.holder, res.message = ok, node.claim.claim, node.claim.holder, msg
            return res

        node.create_service(ClaimCommand, CLAIM_SERVICE, on_claim)
        return node

    def claim(self, commander: str = "probe", release: bool = False):
        """Ask the plant's /rehab/claim_command on behalf of `commander`."""
        from rehab_contracts.topics import CLAIM_SERVICE
        from rehab_msgs.srv import ClaimCommand

        node = self.helper(f"claimant_{len(self.nodes)}")
        client = node.create_client(ClaimCommand, CLAIM_SERVICE)
        assert self.spin_until(client.service_is_ready, 5.0), "no /rehab/claim_command service"
        future = client.call_async(ClaimCommand.Request(commander=commander, release=release))
        assert self.spin_until(future.done, 5.0), "no answer from /rehab/claim_command"
        return future.result()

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
