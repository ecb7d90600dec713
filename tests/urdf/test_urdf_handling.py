"""URDF handling on public robot descriptions (example-robot-data): continuous
joints, mimic joints, prismatic units, limits filled in, massless links refused."""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path
from urllib.parse import urlparse

import numpy as np
import pinocchio as pin
import pytest
from urdf_robots import without

from rehab_contracts.robot_model import RobotModel
from rehab_contracts.urdf_description import LimitFill
from rehab_hw_sim.core.robots import resolve_robot_urdf
from rehab_hw_sim.core.sensors import Encoder
from rehab_hw_sim.core.simulation import PlantConfig, PlantSimulation


def test_revolute_robots_load_as_before(urdf_text):
    ur5 = RobotModel.from_urdf_string(urdf_text("ur5"))
    assert ur5.joint_names == ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
                               "wrist_2_joint", "wrist_3_joint"]
    assert ur5.warnings == [] and ur5.urdf == urdf_text("ur5")  # complete: the text is kept as it is
    assert ur5.effort_limit.tolist() == [150, 150, 150, 28, 28, 28]
    q = np.array([0.3, -1.0, 0.7, 0.2, -0.4, 0.9])
    v = np.linspace(-1, 1, 6)
    a = ur5.forward_dynamics(q, v, np.ones(6))
    assert ur5.inverse_dynamics(q, v, a) == pytest.approx(np.ones(6), abs=1e-9)


def test_fixed_joints_are_dropped_and_the_mimic_finger_is_followed(urdf_text):
    panda = RobotModel.from_urdf_string(urdf_text("panda"))
    assert panda.joint_names == [f"panda_joint{i}" for i in range(1, 8)] + ["panda_finger_joint1"]
    assert "panda_hand_joint" not in panda.joint_names and "panda_joint8" not in panda.joint_names
    assert panda.mimic_joints == {"panda_finger_joint2": ("panda_finger_joint1", 1.0, 0.0)}
    assert panda.nq == 8
    assert panda.joint_kinds[-1] == "prismatic"
    assert panda.position_units[-1] == "m" and panda.effort_units[-1] == "N"
    assert panda.position_units[0] == "rad" and panda.effort_units[0] == "N m"
    # the followed finger moves with the commanded one (both open by the same 0.03 m)
    q = panda.neutral()
    q[7] = 0.03
    pin.framesForwardKinematics(panda.model, panda.data, panda.configuration(q))
    f1 = panda.data.oMf[panda.model.getFrameId("panda_leftfinger")].translation
    f2 = panda.data.oMf[panda.model.getFrameId("panda_rightfinger")].translation
    hand = panda.data.oMf[panda.model.getFrameId("panda_hand")]
    assert np.linalg.norm(hand.actInv(f1) - hand.actInv(f2)) == pytest.approx(2 * 0.03, abs=1e-9)


def test_the_mimic_dynamics_is_the_full_models_projected(urdf_text):
    """M = Gᵀ M_full G and τ = Gᵀ τ_full, G the mimic's q_full = G q map
    (the finger as an independent joint in a Pinocchio model without mimic)."""
    panda = RobotModel.from_urdf_string(urdf_text("panda"))
    full = pin.buildModelFromXML(urdf_text("panda"))
    full.gravity = panda.model.gravity
    data = full.createData()
    g = np.zeros((9, 8))
    g[:8, :8] = np.eye(8)
    g[8, 7] = 1.0
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(panda.lower, panda.upper)
        v, a = rng.normal(size=8), rng.normal(size=8)
        m_full = pin.crba(full, data, g @ q)
        m_full = np.triu(m_full) + np.triu(m_full, 1).T
        assert panda.mass_matrix(q) == pytest.approx(g.T @ m_full @ g, abs=1e-12)
        tau = panda.inverse_dynamics(q, v, a)
        assert tau == pytest.approx(g.T @ pin.rnea(full, data, g @ q, g @ v, g @ a), abs=1e-9)
        assert panda.forward_dynamics(q, v, tau) == pytest.approx(a, abs=1e-7)


def test_continuous_joints_are_angles_unwrapped(urdf_text):
    cont = RobotModel.from_urdf_string(urdf_text("double_pendulum_continuous"))
    assert cont.joint_kinds == ["continuous", "continuous"] and cont.nq == 2 and cont.model.nq == 4
    assert np.all(np.isinf(cont.lower)) and np.all(np.isinf(cont.upper))
    q = np.array([0.4, -1.1])
    turned = q + np.array([2 * math.pi, -4 * math.pi])   # the same pose, two turns away
    assert cont.configuration(q) == pytest.approx([math.cos(0.4), math.sin(0.4), math.cos(-1.1), math.sin(-1.1)])
    assert cont.frame_position(turned, "link2") == pytest.approx(cont.frame_position(q, "link2"), abs=1e-12)
    assert cont.gravity(turned) == pytest.approx(cont.gravity(q), abs=1e-12)
    # the same dynamics as the revolute version of the same pendulum
    rev = RobotModel.from_urdf_string(urdf_text("double_pendulum"))
    v = np.array([0.5, -0.2])
    assert cont.forward_dynamics(q, v, np.zeros(2)) == pytest.approx(rev.forward_dynamics(q, v, np.zeros(2)))
    # the plant integrates the angle on the real line: past pi it goes on growing
    sim = PlantSimulation(cont, PlantConfig(mass_scale=1, coriolis_scale=1, gravity_scale=1, viscous_friction=0,
                                            patient_share=0, pedal_frame="", encoder_resolution_rad=0.0,
                                            initial_positions=(3.0, 0.0), velocity_limits=(100.0, 100.0)))
    sim.v = np.array([5.0, 0.0])
    for _ in range(200):
        sim.step(cont.gravity(sim.q), None)
    assert sim.q[0] > math.pi + 0.5


def test_zero_and_missing_limits_are_filled_with_a_warning_naming_the_joint(urdf_text):
    m = RobotModel.from_urdf_string(urdf_text("double_pendulum"))   # limits 0/0, effort and velocity 0
    assert m.lower == pytest.approx([-math.pi] * 2) and m.upper == pytest.approx([math.pi] * 2)
    assert m.velocity_limit.tolist() == [3.0, 3.0]
    worst = [max(abs(m.gravity(q)[i]) for q in ([0.0, 0.0], [math.pi / 2, 0.0])) for i in range(2)]
    assert m.effort_limit[0] >= 3.0 * worst[0] * 0.99           # 3 x the largest gravity load
    assert all("joint1" in w or "joint2" in w for w in m.warnings) and len(m.warnings) == 6
    assert any("joint1': position limits [0, 0]" in w for w in m.warnings)
    # a revolute joint without <limit> (urdfdom: "not a valid URDF model") loads, filled from parameters
    xml = without(urdf_text("twodofs"), r"<limit[^>]*/>")
    with pytest.raises(ValueError):
        pin.buildModelFromXML(xml)
    fill = LimitFill(position_rad=1.0, velocity_rad_s=2.0, effort_min=7.0, effort_gravity_factor=1.0)
    m2 = RobotModel.from_urdf_string(xml, fill)
    assert m2.lower.tolist() == [-1.0, -1.0] and m2.velocity_limit.tolist() == [2.0, 2.0]
    assert m2.effort_limit.tolist() == [7.0, 7.0]     # TwoDofs turns about z: no gravity load, effort_min
    assert any(w.startswith("joint 'J1' has no <limit>") for w in m2.warnings)
    # the completed URDF is what a node loading the published text gets: no warning the second time
    assert RobotModel.from_urdf_string(m2.urdf).warnings == []


def test_a_moving_link_without_inertia_is_refused_with_its_name(urdf_text):
    xml = urdf_text("twodofs")
    at = xml.index('<link name="Link2"')
    head, link2 = xml[:at], xml[at:]
    inertial = link2[link2.index("<inertial>"):link2.index("</inertial>") + len("</inertial>")]
    massless = head + link2.replace(inertial, "", 1)       # Link2 only (Link1's block is the same text)
    with pytest.raises(ValueError, match="joint 'J2' moves no inertia: link 'Link2'"):
        RobotModel.from_urdf_string(massless)


def test_prismatic_joints_get_a_linear_encoder_quantum(urdf_text):
    panda = RobotModel.from_urdf_string(urdf_text("panda"))
    q0 = (panda.lower + panda.upper) / 2 + 0.0123457
    q0[7] = 0.01234
    sim = PlantSimulation(panda, PlantConfig(pedal_frame="", patient_share=0.0, encoder_resolution_m=1e-4,
                                             initial_positions=tuple(q0)))
    q = sim.measure().q
    assert q[7] == pytest.approx(0.0123, abs=1e-12)                 # the 0.1 mm linear quantum
    quantum = 2 * math.pi / 2**17                                   # the rotary one on the other joints
    assert q[:7] == pytest.approx(np.round(q0[:7] / quantum) * quantum, abs=1e-15)
    assert Encoder([0.1, 0.01]).read(np.array([0.26, 0.026])) == pytest.approx([0.3, 0.03])


def test_package_uris_are_resolved_in_the_description_the_plant_publishes():
    path = resolve_robot_urdf("package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf")
    xml = path.read_text()
    assert "package://" not in xml and "file://" in xml
    meshes = [m.get("filename") for m in ET.fromstring(xml).iter("mesh")]
    assert len(meshes) == 14 and all(u.startswith("file://") for u in meshes)
    assert all(Path(urlparse(u).path).is_file() for u in meshes)


def test_an_unknown_package_is_reported_not_hidden(tmp_path, urdf_text, caplog):
    xml = urdf_text("ur5").replace("package://example-robot-data/", "package://no_such_pkg_here/")
    f = tmp_path / "ur5_elsewhere.urdf"
    f.write_text(xml)
    with caplog.at_level("WARNING"):
        out = resolve_robot_urdf(str(f))
    assert out == f                                        # nothing could be changed
    assert any("package 'no_such_pkg_here' left as package://" in r.getMessage() for r in caplog.records)
