"""Encoder, pedal force sensor, voluntary-torque estimator (zhang2011 eqs. 6-7)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rehab_contracts.robot_model import RobotModel
from rehab_contracts.zhang2011_model import LegParams, static_pedal_force
from rehab_control.core.voluntary_estimator import estimate_voluntary_torque, interaction_mode
from rehab_hw_sim.core.patient import VoluntaryTorqueModel
from rehab_hw_sim.core.sensors import Encoder, PedalForceSensor

URDF = Path(__file__).resolve().parents[2] / "ros_ws/src/rehab_hw_sim/urdf/zhang2011_leg.urdf"
P = LegParams()


@pytest.fixture(scope="module")
def model() -> RobotModel:
    return RobotModel.from_urdf_file(URDF)


def _configs(n: int = 50, seed: int = 0) -> np.ndarray:
    # Foot in front of the hip (eq. 6's denominator > 0) and knee bent.
    rng = np.random.default_rng(seed)
    return rng.uniform([-0.6, -1.5], [0.6, -0.2], size=(n, 2))


def test_encoder_quantisation() -> None:
    enc = Encoder(0.001)
    np.testing.assert_allclose(enc.read(np.array([0.12345, -0.0004, -0.0006])), [0.123, 0.0, -0.001])
    q = np.array([0.123456789, -1.0])
    np.testing.assert_array_equal(Encoder(0.0).read(q), q)
    res = 2 * np.pi / 4096
    err = Encoder(res).read(np.linspace(-2, 2, 1001)) - np.linspace(-2, 2, 1001)
    assert np.max(np.abs(err)) <= res / 2 + 1e-15
    with pytest.raises(ValueError):
        Encoder(-1e-3)


def test_static_force_is_eq6(model: RobotModel) -> None:
    sensor = PedalForceSensor(model, noise_std_n=0.0)
    for q in _configs():
        q1, q2 = q
        fs = ((P.m1 / 2 + P.m2) * P.g * P.a1 * np.cos(q1) + P.m2 / 2 * P.g * P.a2 * np.cos(q1 + q2)) / (
            P.a1 * np.cos(q1) + P.a2 * np.cos(q1 + q2)
        )
        np.testing.assert_allclose(sensor.read(q, np.zeros(2)), [0.0, 0.0, -fs], atol=1e-9)
        # Eq. 6's vertical force balances the weight's hip moment: J_zᵀ Fs = G0[0].
        assert model.planar_jacobian(q, "foot")[1, 0] * fs == pytest.approx(model.gravity(q)[0], abs=1e-9)
    with pytest.raises(ValueError):
        static_pedal_force(np.array([np.pi / 2, 0.0]), P.a1, P.a2, P.m1, P.m2, P.g)


def test_estimator_recovers_voluntary_torque(model: RobotModel) -> None:
    sensor = PedalForceSensor(model, noise_std_n=0.0)
    rng = np.random.default_rng(5)
    for q in _configs():
        tau_h = rng.uniform(-30.0, 30.0, 2)
        force = sensor.read(q, tau_h)
        est, f_vol, fs, pressing = estimate_voluntary_torque(model, "foot", q, force, P.m1, P.m2)
        np.testing.assert_allclose(est, tau_h, atol=1e-9)
        assert fs == pytest.approx(static_pedal_force(q, P.a1, P.a2, P.m1, P.m2, P.g), abs=1e-12)
        assert pressing == pytest.approx(-force[2], abs=0)
        np.testing.assert_allclose(f_vol, [force[0], force[2] + fs], atol=1e-12)


def test_estimator_with_patient_model(model: RobotModel) -> None:
    patient = VoluntaryTorqueModel(model)
    sensor = PedalForceSensor(model, noise_std_n=0.0, bias_n=(1.0, -2.0, 3.0))
    sensor.tare()
    q, qd, qdd = np.array([0.1, -0.9]), np.array([0.3, -0.2]), np.array([1.0, 0.5])
    tau_h = patient.torque(q, qd, qdd)
    np.testing.assert_allclose(tau_h, 0.2 * model.inverse_dynamics(q, qd, qdd), atol=1e-12)
    est, *_ = estimate_voluntary_torque(model, "foot", q, sensor.read(q, tau_h), P.m1, P.m2)
    np.testing.assert_allclose(est, tau_h, atol=1e-9)
    with pytest.raises(ValueError):
        VoluntaryTorqueModel(model, share=1.5)


def test_interaction_mode() -> None:
    assert interaction_mode(0.0, 100.0) == "assist"
    assert interaction_mode(50.0, 100.0) == "assist"
    assert interaction_mode(100.0, 100.0) == "assist"
    assert interaction_mode(100.1, 100.0) == "resist"
    assert interaction_mode(-0.1, 100.0) == "resist"


def test_voluntary_lift_reads_as_assist_and_push_as_resist(model: RobotModel) -> None:
    sensor = PedalForceSensor(model, noise_std_n=0.0)
    q = np.array([0.0, -1.0])
    jac = model.planar_jacobian(q, "foot")
    lift = jac.T @ np.array([0.0, 20.0])  # a torque that pulls the foot up
    push = jac.T @ np.array([0.0, -20.0])
    for tau, mode in ((lift, "assist"), (push, "resist")):
        _, _, fs, pressing = estimate_voluntary_torque(model, "foot", q, sensor.read(q, tau))
        assert interaction_mode(pressing, fs) == mode


def test_noise_is_seeded_and_bias_tare(model: RobotModel) -> None:
    q, tau = np.array([0.2, -0.8]), np.array([3.0, -1.0])
    a = PedalForceSensor(model, seed=7, bias_n=(0.5, 0.0, -1.0))
    b = PedalForceSensor(model, seed=7, bias_n=(0.5, 0.0, -1.0))
    c = PedalForceSensor(model, seed=8, bias_n=(0.5, 0.0, -1.0))
    ra = np.array([a.read(q, tau) for _ in range(200)])
    rb = np.array([b.read(q, tau) for _ in range(200)])
    rc = np.array([c.read(q, tau) for _ in range(200)])
    np.testing.assert_array_equal(ra, rb)
    assert not np.allclose(ra, rc)
    truth = a.true_force(q, tau)
    np.testing.assert_allclose(ra.mean(axis=0), truth + [0.5, 0.0, -1.0], atol=0.15)
    np.testing.assert_allclose(ra.std(axis=0), 0.5, rtol=0.2)
    a.tare()
    after = np.array([a.read(q, tau) for _ in range(200)])
    np.testing.assert_allclose(after.mean(axis=0), truth, atol=0.15)
    with pytest.raises(ValueError):
        PedalForceSensor(model, noise_std_n=-1.0)
    with pytest.raises(ValueError):
        PedalForceSensor(model, bias_n=(0.0, 0.0))
