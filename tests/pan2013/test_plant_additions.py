"""The plant's pan2013 additions: disturbance episodes (twitch, tremor, push
against the motion; seeded), the contact force sensor, and the reduced WAM
joint-3 arm model."""
from __future__ import annotations

import math

import numpy as np
import pytest
from pan2013_helpers import ARM_URDF

from rehab_contracts.robot_model import RobotModel
from rehab_hw_sim.core import pan2013_arm
from rehab_hw_sim.core.disturbance import DisturbanceEpisode, DisturbanceModel, parse_episodes
from rehab_hw_sim.core.sensors import ContactForceSensor
from rehab_hw_sim.core.simulation import PlantConfig, PlantSimulation

DT = 0.001


def torque_series(model: DisturbanceModel, t_end: float, v: float = 0.2) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(0.0, t_end, DT)
    return t, np.array([model.torque(tk, np.zeros(1), np.array([v]))[0] for tk in t])


def test_parse_episodes():
    eps = parse_episodes("tremor 6 1.5 1.0; twitch 3.0 1.0 2.0,;  ")
    assert eps == [DisturbanceEpisode("twitch", 3.0, 1.0, 2.0), DisturbanceEpisode("tremor", 6.0, 1.5, 1.0)]
    assert parse_episodes("") == []
    for bad in ("kick 1 1 1", "twitch 1 1", "twitch 1 0 1", "twitch -1 1 1", "twitch 1 1 x", "push 1 1 nan"):
        with pytest.raises(ValueError):
            parse_episodes(bad)


def test_twitch_pulses_stay_inside_their_episode_and_are_seeded():
    eps = parse_episodes("twitch 1.0 1.0 2.0")
    a = DisturbanceModel(eps, 1, seed=4)
    t, tau = torque_series(a, 3.0)
    assert np.all(tau[(t < 1.0) | (t >= 2.0)] == 0.0)
    assert 0 < np.max(np.abs(tau)) <= 2.0 * 1.2 + 1e-12          # size (1 +- jitter)
    np.testing.assert_array_equal(tau, torque_series(DisturbanceModel(eps, 1, seed=4), 3.0)[1])
    assert not np.array_equal(tau, torque_series(DisturbanceModel(eps, 1, seed=5), 3.0)[1])
    # each pulse is a half-sine of twitch_pulse_s
    assert all(1.0 <= tp <= 2.0 - a.pulse_s for tp, _ in a.realised[0].pulses)


def test_tremor_burst_frequency_and_amplitude():
    m = DisturbanceModel(parse_episodes("tremor 0.0 2.0 1.5"), 1, seed=1, tremor_hz=(6.0, 6.0), size_jitter=0.0)
    t, tau = torque_series(m, 2.0)
    mid = (t > 0.3) & (t < 1.7)
    assert np.max(np.abs(tau[mid])) == pytest.approx(1.5, rel=1e-3)
    crossings = np.count_nonzero(np.diff(np.sign(tau[mid])) != 0)
    assert crossings == pytest.approx(2 * 6.0 * 1.4, abs=2)
    assert abs(tau[0]) < 1e-12                                     # ramped in


def test_push_opposes_the_motion_whichever_way():
    m = DisturbanceModel(parse_episodes("push 0.0 1.0 2.0"), 1, size_jitter=0.0, ramp_s=0.1)
    assert m.torque(0.5, np.zeros(1), np.array([0.3]))[0] == pytest.approx(-2.0 * math.tanh(15), rel=1e-9)
    assert m.torque(0.5, np.zeros(1), np.array([-0.3]))[0] == pytest.approx(2.0 * math.tanh(15), rel=1e-9)
    assert m.torque(0.5, np.zeros(1), np.zeros(1))[0] == 0.0
    assert m.torque(0.05, np.zeros(1), np.array([1.0]))[0] == pytest.approx(-1.0, rel=1e-6)   # half-way up the ramp
    assert m.torque(1.0, np.zeros(1), np.array([1.0]))[0] == 0.0


def test_scale_multiplies_every_size():
    eps = parse_episodes("twitch 0.0 1.0 2.0; tremor 1.0 1.0 1.0")
    a = torque_series(DisturbanceModel(eps, 1, seed=2, scale=1.0), 2.0)[1]
    b = torque_series(DisturbanceModel(eps, 1, seed=2, scale=2.5), 2.0)[1]
    np.testing.assert_allclose(b, 2.5 * a, atol=1e-12)


def test_contact_sensor_reads_the_patient_torque_at_the_handle():
    model = RobotModel.from_urdf_file(ARM_URDF)
    s = ContactForceSensor(model, "handle", noise_std_n=0.0, static_mass_kg=1.0)
    q = np.array([0.3])
    f = s.true_force(q, np.array([2.0]))
    jac = np.reshape(model.frame_jacobian(q, "handle"), (6, 1))[:3]
    assert (jac.T @ f)[0] == pytest.approx(2.0)                   # J^T F = tau
    assert f[2] == pytest.approx(-model.g)                        # the resting arm's weight
    assert np.linalg.norm(f[:2]) == pytest.approx(2.0 / 0.395, rel=1e-6)
    noisy = ContactForceSensor(model, "handle", noise_std_n=0.5, bias_n=(1.0, 0, 0), seed=3)
    a = noisy.read(q, np.zeros(1))
    assert np.array_equal(a, ContactForceSensor(model, "handle", 0.5, (1.0, 0, 0), 3).read(q, np.zeros(1)))
    noisy.tare()
    assert abs(np.mean([noisy.read(q, np.zeros(1))[0] for _ in range(400)])) < 0.1


def arm_config(**kw) -> PlantConfig:
    base = dict(dt=DT, mass_scale=1.0, coriolis_scale=1.0, gravity_scale=1.0, viscous_friction=0.91,
                patient_share=0.0, pedal_frame="handle", force_sensor="contact", pedal_noise_std_n=0.0,
                initial_positions=(-0.45,), effort_limits=(50.0,), velocity_limits=(3.0,))
    base.update(kw)
    return PlantConfig(**base)


def test_plant_adds_the_disturbance_to_the_patient_torque_and_the_sensor():
    model = RobotModel.from_urdf_file(ARM_URDF)
    sim = PlantSimulation(model, arm_config(disturbances="tremor 0.0 1.0 2.0", seed=7))
    quiet = PlantSimulation(RobotModel.from_urdf_file(ARM_URDF), arm_config())
    for _ in range(300):
        sim.step(np.zeros(1), None)
        quiet.step(np.zeros(1), None)
    m = sim.measure()
    expected = sim.disturbance.torque((sim.step_index - 1) * DT, np.zeros(1), np.zeros(1))
    assert m.patient_torque[0] == pytest.approx(expected[0]) and m.patient_torque[0] != 0.0
    jac = np.reshape(model.frame_jacobian(sim.q, "handle"), (6, 1))[:3]
    assert (jac.T @ m.pedal_force)[0] == pytest.approx(m.patient_torque[0], rel=1e-9)
    assert abs(sim.q[0] - quiet.q[0]) > 1e-4                      # and it moves the arm
    assert quiet.measure().patient_torque[0] == 0.0


def test_plant_refuses_bad_disturbance_parameters():
    model = RobotModel.from_urdf_file(ARM_URDF)
    with pytest.raises(ValueError):
        PlantSimulation(model, arm_config(disturbances="twitch 1 1"))
    with pytest.raises(ValueError):
        PlantSimulation(model, arm_config(force_sensor="magic"))
    with pytest.raises(ValueError):
        PlantSimulation(model, arm_config(disturbances="twitch 1 1 1", disturbance_joint=3))


def test_the_urdf_is_the_generators_and_pinocchio_loads_it():
    assert ARM_URDF.read_text() == pan2013_arm.urdf()
    model = RobotModel.from_urdf_file(ARM_URDF)
    assert model.joint_names == ["wam_j3"] and model.nq == 1
    for q in (-0.45, 0.0, 0.45):
        assert model.mass_matrix(np.array([q]))[0, 0] == pytest.approx(pan2013_arm.j3_inertia(), rel=1e-7)
        assert abs(model.gravity(np.array([q]))[0]) < 1e-12          # horizontal plane: J3's axis is vertical
    assert np.linalg.norm(model.frame_position(np.zeros(1), "handle")[:2]) == pytest.approx(0.395)


def test_arm_model_components_by_hand():
    # Barrett's link 3 COM is 7 mm off the J3 axis: its inertia about the axis is I_yy + m r^2
    m3, c3, i3 = pan2013_arm.LINK3
    r = 0.045 + c3[0]
    expected3 = i3[3] + m3 * (r * r + c3[2] ** 2)
    assert pan2013_arm.ROTOR_INERTIA == pytest.approx(0.0669, abs=1e-4)
    mass, com, inertia, segments = pan2013_arm.subject_arm()
    assert mass == pytest.approx(0.05 * 75.0)                        # Winter: 2.8 + 1.6 + 0.6 % of body mass
    upper = segments[0]
    assert np.linalg.norm(upper[2][:2]) == pytest.approx(0.436 * 0.186 * 1.75)   # COM 0.436 L from the shoulder
    assert pan2013_arm.j3_inertia() > pan2013_arm.ROTOR_INERTIA + expected3 + inertia[2, 2]
