"""The sine reference source (pehlivan2013's wrist sinusoid)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from rehab_contracts.robot_model import RobotModel
from rehab_control.core.reference_stream import build_stream
from rehab_control.core.sine_trajectory import JointSine

WRIST = Path(__file__).resolve().parents[2] / "ros_ws" / "src" / "rehab_hw_sim" / "urdf" / "pehlivan2013_wrist.urdf"
P = {"source": "sine", "sine_amplitude_rad": 0.3, "sine_frequency_hz": 0.95, "sine_offset_rad": 0.0,
     "sine_joint": 0, "max_velocity": [0.0], "limit_margin_rad": 0.0}


def test_sine_derivatives_are_analytic():
    s = JointSine()
    h = 1e-6
    for t in (0.0, 0.3, 1.7):
        q, qd, qdd = s.sample(t)
        assert qd[0] == pytest.approx((s.sample(t + h)[0][0] - s.sample(t - h)[0][0]) / (2 * h), abs=1e-6)
        assert qdd[0] == pytest.approx((s.sample(t + h)[1][0] - s.sample(t - h)[1][0]) / (2 * h), abs=1e-4)
    # peak speed 0.3 * 2 pi * 0.95 = 1.79 rad/s, under the paper's ~111 deg/s ceiling
    assert max(abs(s.sample(t)[1][0]) for t in np.linspace(0, 1.1, 500)) < math.radians(111)


def test_sine_stream_follows_the_sine_and_refuses_a_plan_outside_the_range():
    model = RobotModel.from_urdf_file(WRIST)
    stream = build_stream(model, P, 1e-3)
    r = stream.sample(250)
    assert r.q[0] == pytest.approx(0.3 * math.sin(2 * math.pi * 0.95 * 0.25), abs=1e-12)
    with pytest.raises(ValueError, match="range"):
        build_stream(model, {**P, "sine_amplitude_rad": 2.0}, 1e-3)
    # a ceiling below the sine's speed clamps it (pehlivan2013 eq. 11)
    slow = build_stream(model, {**P, "max_velocity": [0.5]}, 1e-3)
    qs = [slow.sample(k).q[0] for k in range(300)]
    assert np.max(np.abs(np.diff(qs))) <= 0.5e-3 + 1e-12


def test_the_other_joints_hold_the_start_pose():
    """The sine moves one joint; every other joint stays where the robot
    started (the first measured position), not at 0."""
    leg = RobotModel.from_urdf_file(WRIST.parent / "zhang2011_leg.urdf")
    start = np.array([0.49, -0.99])
    stream = build_stream(leg, {**P, "sine_joint": 0, "sine_offset_rad": 0.49, "sine_amplitude_rad": 0.1}, 1e-3)
    first = stream.sample(0, start)
    assert first.q.tolist() == pytest.approx([0.49, -0.99])
    for k in range(1, 701):
        r = stream.sample(k, start + 0.2)          # later measurements do not move the held pose
        assert r.q[1] == pytest.approx(-0.99, abs=1e-12)
        assert r.qd[1] == 0.0 and r.qdd[1] == 0.0
        assert r.q[0] == pytest.approx(0.49 + 0.1 * math.sin(2 * math.pi * 0.95 * k * 1e-3), abs=1e-12)


def test_the_hold_pose_needs_one_value_per_joint():
    with pytest.raises(ValueError, match="hold"):
        JointSine(n_joints=2, hold=(0.1,))
    assert JointSine(n_joints=2, joint=1, hold=(0.3, 0.0)).sample(0.0)[0].tolist() == [0.3, 0.0]
