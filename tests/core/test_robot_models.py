"""The other robots' URDFs: Physiotherobot (akdogan2011) and the wrist
(pehlivan2013), loaded by Pinocchio, with the papers' figures."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from rehab_contracts.robot_model import RobotModel
from rehab_hw_sim.core.physiotherobot import physiotherobot_urdf, segments

URDF = Path(__file__).resolve().parents[2] / "ros_ws" / "src" / "rehab_hw_sim" / "urdf"


def test_shipped_physiotherobot_urdf_is_the_generators_default():
    assert (URDF / "physiotherobot.urdf").read_text() == physiotherobot_urdf()


def test_physiotherobot_has_the_papers_ranges_torques_and_speeds():
    m = RobotModel.from_urdf_string(physiotherobot_urdf())
    assert m.joint_names == ["hip_abduction", "hip_flexion", "knee_flexion"]
    assert np.allclose(np.degrees(m.lower), [0, -15, -35], atol=1e-4)
    assert np.allclose(np.degrees(m.upper), [120, 45, 90], atol=1e-4)
    assert np.allclose(m.effort_limit, [92, 188, 115])
    assert np.allclose(np.degrees(m.velocity_limit), [450, 900, 360], atol=1e-2)
    # the calf sensor sits at the paper's 0.55 m calf below the 0.441 m thigh
    assert m.frame_position(np.zeros(3), "calf_sensor") == pytest.approx([0.245 * 1.8 + 0.55, 0, 0])


def test_physiotherobot_gravity_is_the_legs_weight():
    s = segments(80.0, 1.8, calf_length_m=0.55)
    m = RobotModel.from_urdf_string(physiotherobot_urdf())
    g = m.gravity(np.zeros(3))
    # leg straight on the bed: the hip holds both segments' weight moments
    hip = 9.81 * (s.thigh_mass_kg * s.thigh_com_m + s.calf_mass_kg * (s.thigh_length_m + s.calf_com_m))
    assert g[1] == pytest.approx(hip, rel=1e-5)  # the URDF rounds to 1 um
    assert g[2] == pytest.approx(-9.81 * s.calf_mass_kg * s.calf_com_m, rel=1e-5)
    assert g[0] == pytest.approx(0.0, abs=1e-12)  # abduction is about the vertical


def test_segments_scale_with_the_patient_and_refuse_the_implausible():
    small, large = segments(50, 1.6), segments(100, 1.95)
    assert large.thigh_mass_kg > small.thigh_mass_kg and large.thigh_length_m > small.thigh_length_m
    assert segments(80, 1.8).calf_length_m == pytest.approx(0.246 * 1.8)
    with pytest.raises(ValueError, match="100 kg"):
        segments(120, 1.8)
    with pytest.raises(ValueError, match="height"):
        segments(80, 3.0)


def test_wrist_with_the_relaxed_hand_load():
    m = RobotModel.from_urdf_file(URDF / "pehlivan2013_wrist.urdf")
    loaded = m.with_payload("hand_load", 1.0)
    assert m.joint_names == ["wrist_flexion"]
    # horizontal-plane flexion: no gravity on the axis, the load is inertia
    assert np.allclose(loaded.gravity(np.array([0.3])), 0.0, atol=1e-12)
    assert loaded.mass_matrix(np.zeros(1))[0, 0] - m.mass_matrix(np.zeros(1))[0, 0] == pytest.approx(0.07 ** 2)
    # the reference's ceiling (pehlivan2013 Fig. 3: ~111 deg/s) is under the joint's limit
    assert math.degrees(m.velocity_limit[0]) > 111
    with pytest.raises(ValueError):
        m.with_payload("hand_load", -1.0)
