"""Fixtures of the playback and analysis tests (helpers in helpers.py)."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

from .helpers import SAMPLE, Harness, domain, domain_in_use, write_known_session


@pytest.fixture(scope="session")
def ros_context():
    """rclpy's default context, in a DDS domain no other graph on this machine uses right now
    (a session or test run elsewhere publishing /joint_states would otherwise reach these tests)."""
    import rclpy

    if rclpy.ok():  # already initialised by another test directory's fixture: share it
        yield
        return
    saved = os.environ.get("ROS_DOMAIN_ID")
    if saved is None or domain_in_use(int(saved)):
        os.environ["ROS_DOMAIN_ID"] = str(domain(90))
    rclpy.init()
    try:
        yield
    finally:
        rclpy.try_shutdown()
        if saved is None:
            os.environ.pop("ROS_DOMAIN_ID", None)
        else:
            os.environ["ROS_DOMAIN_ID"] = saved


@pytest.fixture
def harness(ros_context):
    h = Harness()
    yield h
    h.close()


@pytest.fixture(scope="session")
def sample() -> Path:
    if not (SAMPLE / "metadata.yaml").is_file():
        pytest.fail(f"the sample bag {SAMPLE} is missing (record it: scripts/rehab up zhang2011 --duration 2 "
                    "--bag bags/sample)")
    return SAMPLE


@pytest.fixture(scope="session")
def known_bag(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("known") / "session"
    write_known_session(path)
    return path

