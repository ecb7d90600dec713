"""zhang2011 "real" plant and the integrators."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rehab_contracts.robot_model import RobotModel
from rehab_contracts.zhang2011_model import (
    LegParams,
    coriolis_matrix_v0,
    gravity_g0,
    mass_matrix_m0,
)
from rehab_hw_sim.core.integrator import rk4_step, semi_implicit_euler_step
from rehab_hw_sim.core.real_plant import RealPlant

URDF = Path(__file__).resolve().parents[2] / "ros_ws/src/rehab_hw_sim/urdf/zhang2011_leg.urdf"
P = LegParams()


@pytest.fixture(scope="module")
def model() -> RobotModel:
    return RobotModel.from_urdf_file(URDF)


def _states(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform([-1.5, -2.6, -3, -3, -50, -50], [1.5, 0.0, 3, 3, 50, 50], size=(n, 6))


def test_unit_scales_no_friction_is_aba(model: RobotModel) -> None:
    plant = RealPlant(model, 1.0, 1.0, 1.0, 0.0)
    for s in _states(50, 0):
        q, v, tau = s[:2], s[2:4], s[4:]
        np.testing.assert_allclose(plant.acceleration(q, v, tau), model.forward_dynamics(q, v, tau), atol=1e-10)


def test_default_plant_closed_form(model: RobotModel) -> None:
    plant = RealPlant(model)
    assert plant.mass_scale == plant.coriolis_scale == plant.gravity_scale == 0.8
    np.testing.assert_array_equal(plant.viscous_friction, [1.2, 1.2])
    for s in _states(50, 1):
        q, v, tau = s[:2], s[2:4], s[4:]
        rhs = tau - 0.8 * coriolis_matrix_v0(q, v, P) @ v - 0.8 * gravity_g0(q, P) - 1.2 * v
        expected = np.linalg.solve(0.8 * mass_matrix_m0(q, P), rhs)
        np.testing.assert_allclose(plant.acceleration(q, v, tau), expected, atol=1e-9)


def test_per_joint_friction(model: RobotModel) -> None:
    plant = RealPlant(model, 1.0, 1.0, 1.0, [0.5, 2.0])
    q, v = np.array([0.2, -0.7]), np.array([1.0, -2.0])
    expected = model.forward_dynamics(q, v, -np.array([0.5, 2.0]) * v)
    np.testing.assert_allclose(plant.acceleration(q, v, np.zeros(2)), expected, atol=1e-10)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"mass_scale": 0.0},
        {"mass_scale": -0.8},
        {"coriolis_scale": float("nan")},
        {"gravity_scale": float("inf")},
        {"viscous_friction": -1.2},
        {"viscous_friction": [1.2, float("nan")]},
        {"viscous_friction": [1.2, 1.2, 1.2]},
    ],
)
def test_invalid_parameters_raise(model: RobotModel, kwargs: dict) -> None:
    with pytest.raises(ValueError):
        RealPlant(model, **kwargs)


def _energy(q: np.ndarray, v: np.ndarray) -> float:
    kin = 0.5 * v @ mass_matrix_m0(q, P) @ v
    pot = P.g * (
        P.m1 * P.a1 / 2 * np.sin(q[0]) + P.m2 * (P.a1 * np.sin(q[0]) + P.a2 / 2 * np.sin(q[0] + q[1]))
    )
    return float(kin + pot)


def test_rk4_conserves_energy_better_than_euler(model: RobotModel) -> None:
    accel = RealPlant(model, 1.0, 1.0, 1.0, 0.0).acceleration
    dt, steps = 1e-3, 2000
    q0, v0, tau = np.array([0.8, -0.3]), np.zeros(2), np.zeros(2)
    e0 = _energy(q0, v0)

    q, v = q0, v0
    rk4_drift = 0.0
    for _ in range(steps):
        q, v = rk4_step(accel, q, v, tau, dt)
        rk4_drift = max(rk4_drift, abs(_energy(q, v) - e0))

    q, v = q0, v0
    euler_drift = 0.0
    for _ in range(steps):
        q, v = q + dt * v, v + dt * accel(q, v, tau)  # explicit Euler
        euler_drift = max(euler_drift, abs(_energy(q, v) - e0))

    assert rk4_drift < 1e-4 * abs(e0)
    assert euler_drift > 1e3 * rk4_drift


def test_semi_implicit_euler_step(model: RobotModel) -> None:
    accel = RealPlant(model).acceleration
    q, v, tau, dt = np.array([0.3, -0.6]), np.array([0.5, -1.0]), np.array([10.0, 2.0]), 1e-3
    qn, vn = semi_implicit_euler_step(accel, q, v, tau, dt)
    v_expected = v + dt * accel(q, v, tau)
    np.testing.assert_allclose(vn, v_expected, atol=1e-15)
    np.testing.assert_allclose(qn, q + dt * v_expected, atol=1e-15)
    # Agrees with RK4 to first order over one step.
    qr, vr = rk4_step(accel, q, v, tau, dt)
    assert np.max(np.abs(vn - vr)) < 10 * dt**2 * np.max(np.abs(accel(q, v, tau))) + 1e-6


def test_rk4_holds_torque_and_is_fourth_order() -> None:
    # q̈ = τ (unit mass): exact q = q0 + v0 t + τ t²/2 under a held torque.
    accel = lambda q, v, tau: tau  # noqa: E731
    q, v = rk4_step(accel, np.array([1.0]), np.array([2.0]), np.array([3.0]), 0.1)
    np.testing.assert_allclose(q, [1.0 + 0.2 + 1.5 * 0.01], atol=1e-14)
    np.testing.assert_allclose(v, [2.3], atol=1e-14)
    # Harmonic oscillator: one-step error ~ dt^5.
    osc = lambda q, v, tau: -q  # noqa: E731
    errs = []
    for dt in (0.1, 0.05):
        qn, vn = rk4_step(osc, np.array([1.0]), np.array([1.0]), np.zeros(1), dt)
        exact = np.array([np.cos(dt) + np.sin(dt), np.cos(dt) - np.sin(dt)])
        errs.append(np.linalg.norm(np.concatenate((qn, vn)) - exact))
    assert 25.0 < errs[0] / errs[1] < 40.0  # 2^5 = 32
