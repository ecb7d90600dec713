"""The models the HMI's modes run on: Physiotherobot with the limb in its own
links, the thigh/calf sensor split, the simulated patient and therapist, and
the limb_impedance law (a push makes it yield; stable on the hip; the
isokinetic hold; the ROM wall)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from rehab_contracts.limb_split import split_model
from rehab_contracts.motion_profile import Path
from rehab_contracts.robot_model import RobotModel
from rehab_control.core.laws.base import LawInput
from rehab_control.core.laws.limb_impedance import LimbImpedanceLaw, LimbImpedanceSettings
from rehab_hw_sim.core.limb_motion import THERAPIST_HAND, MotionConfig
from rehab_hw_sim.core.limb_sensors import LimbForceSensors
from rehab_hw_sim.core.patient_motion import PatientConfig, PatientMotion
from rehab_hw_sim.core.physiotherobot import physiotherobot_urdf
from rehab_hw_sim.core.therapist import TherapistHand, therapist_config

SPLIT = RobotModel.from_urdf_string(physiotherobot_urdf(80, 1.8, None, 0.55, split=True))
D = math.pi / 180


def test_split_urdf_has_the_shipped_dynamics_and_separable_limb():
    full = RobotModel.from_urdf_string(physiotherobot_urdf())
    rng = np.random.default_rng(1)
    for _ in range(20):
        q, v = rng.uniform([0, -0.2, -0.5], [2, 0.7, 1.5]), rng.normal(size=3)
        assert np.allclose(full.mass_matrix(q), SPLIT.mass_matrix(q), atol=1e-5)
        assert np.allclose(full.nonlinear_effects(q, v), SPLIT.nonlinear_effects(q, v), atol=1e-4)
        robot, limb, has = split_model(SPLIT)
        assert has and np.allclose(robot.gravity(q) + limb.gravity(q), SPLIT.gravity(q), atol=1e-9)
    assert np.allclose(full.frame_position(np.zeros(3), "calf_sensor"), SPLIT.frame_position(np.zeros(3), "calf_sensor"))


def test_sensors_carry_exactly_what_the_limb_passes_on():
    s = LimbForceSensors(SPLIT, noise_std_n=0.0)
    q, v, a = np.array([0.1, 0.6, 0.9]), np.array([0.1, -0.3, 0.5]), np.array([0.5, 1.0, -2.0])
    tau_h = np.array([1.0, 20.0, -7.0])
    f = s.split(q, s.transmitted(q, v, a, tau_h))
    jt, jc = (SPLIT.frame_jacobian(q, fr)[:3] for fr in ("thigh_sensor", "calf_sensor"))
    _, limb, _ = split_model(SPLIT)
    assert np.allclose(jt.T @ f["thigh"] + jc.T @ f["calf"], tau_h - limb.inverse_dynamics(q, v, a), atol=1e-9)
    # the calf force is perpendicular to the calf (least force for the knee row)
    assert abs(np.dot(f["calf"], jc[:, 2])) > 0
    # at rest, no muscle torque: the calf sensor carries the calf's weight about the knee
    f0 = s.split(q, s.transmitted(q, 0 * v, 0 * a, 0 * tau_h))
    assert np.linalg.norm(f0["calf"]) * 0.55 == pytest.approx(abs(limb.gravity(q)[2]), rel=1e-6)


def test_bias_is_removed_by_the_tare_and_noise_is_seeded():
    a = LimbForceSensors(SPLIT, noise_std_n=0.3, bias_n={"calf": (2.0, 0, 0)}, seed=4)
    b = LimbForceSensors(SPLIT, noise_std_n=0.3, bias_n={"calf": (2.0, 0, 0)}, seed=4)
    q, z = np.array([0.1, 0.6, 0.9]), np.zeros(3)
    ra, rb = a.read(q, z, z, z), b.read(q, z, z, z)
    assert np.array_equal(ra["calf"], rb["calf"])
    true = a.split(q, a.transmitted(q, z, z, z))["calf"]
    a.tare()
    assert np.mean([a.read(q, z, z, z)["calf"][0] - true[0] for _ in range(400)]) == pytest.approx(0, abs=0.05)
    assert abs(ra["calf"][0] - true[0] - 2.0) < 1.5


def test_lspb_path_never_overshoots_and_keeps_the_speed():
    p = Path([20 * D, 80 * D, 20 * D], 20 * D, 100 * D, 0.3)
    t = np.arange(0, p.t_end, 1e-3)
    q = np.array([p.sample(x)[0] for x in t])
    v = np.array([p.sample(x)[1] for x in t])
    assert q.max() <= 80 * D + 1e-12 and q.min() >= 20 * D - 1e-12
    assert np.abs(v).max() == pytest.approx(20 * D)
    assert np.allclose(np.gradient(q, 1e-3)[5:-5], v[5:-5], atol=2e-3)


def test_patient_behaviours():
    with pytest.raises(ValueError, match="behaviour"):
        PatientConfig.from_dict({"behaviour": "dance"})
    with pytest.raises(ValueError, match="unknown patient field"):
        PatientConfig.from_dict({"behaviour": "move", "colour": 1})
    q = np.array([2 * D, 40 * D, 20 * D])
    relaxed = PatientMotion(SPLIT, PatientConfig(behaviour="relaxed"))
    assert not relaxed.torque(1.0, q, np.zeros(3)).any()
    mover = PatientMotion(SPLIT, PatientConfig(behaviour="move", rom_deg=(20, 80), speed_deg_s=20, start_s=0.0))
    tau = mover.torque(0.5, q, np.zeros(3))    # the intent has moved on: the patient pulls toward flexion
    _, limb, _ = split_model(SPLIT)
    assert tau[2] > limb.gravity(q)[2] and tau[0] == tau[1] == 0.0
    resist = PatientMotion(SPLIT, PatientConfig(behaviour="resist", resist_onset_s=1.0, resist_ramp_s=0.5))
    assert resist.torque(0.5, q, np.zeros(3))[2] == 0.0
    resist.torque(1.0, q, np.zeros(3))
    assert resist.torque(1.6, q + np.array([0, 0, 0.1]), np.zeros(3))[2] < -20.0   # it resists the motion


def test_patient_and_therapist_share_one_motion_config():
    """The same fields, parsing and checks; the therapist's hand has its own defaults and no behaviour."""
    th = therapist_config({"rom_deg": [20, 60], "speed_deg_s": 25})
    assert type(th) is MotionConfig and isinstance(PatientConfig(), MotionConfig)
    assert th.rom_deg == (20, 60) and th.repetitions == THERAPIST_HAND["repetitions"] == 2
    assert {f: getattr(th, f) for f in THERAPIST_HAND if f != "rom_deg"} == \
        {f: v for f, v in THERAPIST_HAND.items() if f != "rom_deg"}
    with pytest.raises(ValueError, match="unknown therapist field"):
        therapist_config({"behaviour": "move"})
    with pytest.raises(ValueError, match="therapist speed_deg_s must be positive"):
        therapist_config({"speed_deg_s": 0})
    with pytest.raises(ValueError, match="patient rom_deg needs two different angles"):
        PatientConfig.from_dict({"behaviour": "move", "rom_deg": [30, 30]})
    # one intended motion: a patient who moves and the therapist's hand follow the same path
    cfg = {"rom_deg": [20, 60], "speed_deg_s": 25, "repetitions": 1}
    hand = TherapistHand(SPLIT, therapist_config(cfg))
    mover = PatientMotion(SPLIT, PatientConfig.from_dict({"behaviour": "move", **cfg}, defaults=THERAPIST_HAND))
    for t in (0.0, 0.7, 1.3, 2.9):
        assert hand.path.sample(t) == mover.intent(t)


def law(**kw) -> LimbImpedanceLaw:
    """The law with the settings of `kw` (the li_ fields without their prefix)."""
    base = dict(impedance_mass=(0.5, 0.5, 0.9), impedance_damping=(150, 150, 0.0),
                impedance_stiffness=(3000, 3000, 0.0), li_joint=2)
    return LimbImpedanceLaw(SPLIT, LimbImpedanceSettings(**{**base, **{"li_" + k: v for k, v in kw.items()}}))


def x_at(q, v=None, tau_ext=None, qd=None):
    v = np.zeros(3) if v is None else v
    return LawInput(0.0, q, v, q if qd is None else qd, np.zeros(3), np.zeros(3), 1e-3, tau_ext)


def test_a_push_makes_the_robot_yield_and_held_joints_hold():
    q = np.array([2 * D, 40 * D, 50 * D])
    robot, limb, _ = split_model(SPLIT)
    still = law(force_filter_s=0.0).compute(x_at(q, tau_ext=np.zeros(3)))
    push = law(force_filter_s=0.0).compute(x_at(q, tau_ext=np.array([0, 0, 5.0])))
    # the robot body: M_r q'' = tau + tau_ext - h_r -> the knee accelerates in the push's direction
    a_still = np.linalg.solve(robot.mass_matrix(q), still + np.zeros(3) - robot.gravity(q))
    a_push = np.linalg.solve(robot.mass_matrix(q), push + np.array([0, 0, 5.0]) - robot.gravity(q))
    assert a_push[2] > a_still[2] + 1.0
    # held joints: the whole leg's gravity (robot + limb)
    assert still[1] == pytest.approx(SPLIT.gravity(q)[1])


def test_limb_gravity_and_load_torque_and_wall():
    q = np.array([2 * D, 40 * D, 50 * D])
    _, limb, _ = split_model(SPLIT)
    carry = law(limb_gravity=1.0, force_filter_s=0.0).compute(x_at(q, tau_ext=np.zeros(3)))
    free = law(limb_gravity=0.0, force_filter_s=0.0).compute(x_at(q, tau_ext=np.zeros(3)))
    # carrying the limb: the robot adds the limb's gravity torque through its impedance
    robot, _, _ = split_model(SPLIT)
    mrr = robot.mass_matrix(q)[2, 2]
    assert carry[2] - free[2] == pytest.approx(mrr / 0.9 * limb.gravity(q)[2], rel=1e-6)
    loaded = law(load_torque=-18.0, force_filter_s=0.0).compute(x_at(q, tau_ext=np.zeros(3)))
    assert loaded[2] < free[2]
    inside = law(rom_min=20 * D, rom_max=57.6 * D, wall_stiffness=2000, force_filter_s=0.0)
    past = inside.compute(x_at(np.array([2 * D, 40 * D, 60 * D]), tau_ext=np.zeros(3)))
    ok = law(force_filter_s=0.0).compute(x_at(np.array([2 * D, 40 * D, 60 * D]), tau_ext=np.zeros(3)))
    assert past[2] < ok[2]   # pushed back toward the ROM
    with pytest.raises(ValueError):
        law(rom_min=1.0, rom_max=0.5)
    with pytest.raises(ValueError):
        law(joint=5)


def test_isokinetic_resists_only_above_the_set_speed():
    q = np.array([2 * D, 40 * D, 50 * D])
    iso = law(iso_speed=20 * D, iso_gain=600, force_filter_s=0.0)
    off = law(force_filter_s=0.0)
    push = np.array([0, 0, 10.0])
    slow, fast = np.array([0, 0, 10 * D]), np.array([0, 0, 30 * D])
    assert iso.compute(x_at(q, slow, push))[2] == pytest.approx(off.compute(x_at(q, slow, push))[2])
    assert iso.compute(x_at(q, fast, push))[2] < off.compute(x_at(q, fast, push))[2] - 5.0
