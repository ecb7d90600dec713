"""The Pinocchio model of the zhang2011 URDF against the paper's closed form."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rehab_contracts.robot_model import RobotModel
from rehab_contracts.zhang2011_model import (
    LegParams,
    coriolis_matrix_v0,
    forward_kinematics,
    gravity_g0,
    inverse_kinematics,
    mass_matrix_m0,
    planar_jacobian,
    planar_jacobian_dot_times_qdot,
)

URDF = Path(__file__).resolve().parents[2] / "ros_ws/src/rehab_hw_sim/urdf/zhang2011_leg.urdf"
P = LegParams()


@pytest.fixture(scope="module")
def model() -> RobotModel:
    return RobotModel.from_urdf_file(URDF)


def _samples(n: int = 200, seed: int = 0) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    q = rng.uniform([-1.571, -2.618], [1.571, 0.0], size=(n, 2))
    v = rng.uniform(-3.0, 3.0, size=(n, 2))
    return list(zip(q, v, strict=False))


def test_metadata(model: RobotModel) -> None:
    assert model.joint_names == ["hip_flexion", "knee_flexion"]
    assert model.nq == 2
    np.testing.assert_allclose(model.lower, [-1.571, -2.618])
    np.testing.assert_allclose(model.upper, [1.571, 0.0])
    np.testing.assert_allclose(model.effort_limit, [200.0, 200.0])
    np.testing.assert_allclose(model.velocity_limit, [3.0, 3.0])
    np.testing.assert_allclose(model.link_lengths(), [P.a1, P.a2], atol=1e-15)
    np.testing.assert_allclose(model.model.gravity.linear, [0.0, 0.0, -9.81])
    assert "hip_flexion" in model.urdf
    assert RobotModel.from_urdf_string(model.urdf).joint_names == model.joint_names


def test_unknown_frame_raises(model: RobotModel) -> None:
    with pytest.raises(ValueError, match="unknown frame"):
        model.frame_position(np.zeros(2), "toe")


def test_dynamics_match_paper(model: RobotModel) -> None:
    for q, v in _samples():
        m = model.mass_matrix(q)
        np.testing.assert_allclose(m, mass_matrix_m0(q, P), rtol=0, atol=1e-9)
        np.testing.assert_array_equal(m, m.T)
        np.testing.assert_allclose(model.gravity(q), gravity_g0(q, P), rtol=0, atol=1e-9)
        v0v = coriolis_matrix_v0(q, v, P) @ v
        np.testing.assert_allclose(model.coriolis(q, v), v0v, rtol=0, atol=1e-9)
        np.testing.assert_allclose(
            model.nonlinear_effects(q, v), v0v + gravity_g0(q, P), rtol=0, atol=1e-9
        )
        np.testing.assert_allclose(model.coriolis_matrix(q, v), coriolis_matrix_v0(q, v, P), atol=1e-9)


def test_forward_inverse_dynamics_round_trip(model: RobotModel) -> None:
    rng = np.random.default_rng(1)
    for q, v in _samples(50, seed=2):
        a = rng.uniform(-10.0, 10.0, 2)
        tau = model.inverse_dynamics(q, v, a)
        np.testing.assert_allclose(
            tau, mass_matrix_m0(q, P) @ a + coriolis_matrix_v0(q, v, P) @ v + gravity_g0(q, P),
            atol=1e-9,
        )
        np.testing.assert_allclose(model.forward_dynamics(q, v, tau), a, atol=1e-9)


def test_kinematics_match_closed_form(model: RobotModel) -> None:
    for q, v in _samples(100, seed=3):
        x, y = forward_kinematics(q, P.a1, P.a2)
        np.testing.assert_allclose(model.frame_position(q, "foot"), [x, 0.0, y], atol=1e-12)
        jac = model.frame_jacobian(q, "foot")
        assert jac.shape == (6, 2)
        np.testing.assert_allclose(jac[1], 0.0, atol=1e-15)
        np.testing.assert_allclose(jac[4], [-1.0, -1.0], atol=1e-15)  # rotation about -y
        pj = model.planar_jacobian(q, "foot")
        np.testing.assert_allclose(pj, planar_jacobian(q, P.a1, P.a2), atol=1e-12)
        drift = model.frame_jacobian_dot_times_v(q, v, "foot")
        np.testing.assert_allclose(
            drift[[0, 2]], planar_jacobian_dot_times_qdot(q, v, P.a1, P.a2), atol=1e-12
        )
        np.testing.assert_allclose(drift[3:], 0.0, atol=1e-12)


def test_positive_hip_angle_lifts_the_thigh(model: RobotModel) -> None:
    knee = model.frame_position(np.array([0.5, 0.0]), "foot")
    assert knee[2] > 0.0 and knee[0] > 0.0
    flexed = model.frame_position(np.array([0.0, -0.5]), "foot")
    assert flexed[2] < 0.0


def test_ik_of_fk_is_identity() -> None:
    for q, _ in _samples(200, seed=4):
        if q[1] > -1e-3:  # the straight leg is the branch point of IK
            continue
        x, y = forward_kinematics(q, P.a1, P.a2)
        np.testing.assert_allclose(inverse_kinematics(x, y, P.a1, P.a2), q, atol=1e-9)
        q_back = inverse_kinematics(x, y, P.a1, P.a2)
        np.testing.assert_allclose(forward_kinematics(q_back, P.a1, P.a2), (x, y), atol=1e-12)


def test_ik_matches_paper_formula_on_its_domain() -> None:
    x, y = 0.6, 0.05
    r = np.hypot(x, y)
    q2 = -np.arccos((x * x + y * y - P.a1**2 - P.a2**2) / (2 * P.a1 * P.a2))
    q1 = np.arcsin(y / r) - np.arctan(P.a2 * np.sin(q2) / (P.a1 + P.a2 * np.cos(q2)))
    np.testing.assert_allclose(inverse_kinematics(x, y, P.a1, P.a2), [q1, q2], atol=1e-14)


@pytest.mark.parametrize("xy", [(0.63, 0.63), (0.84, 0.0), (0.0, 0.005), (0.0, 0.0)])
def test_ik_out_of_reach_raises(xy: tuple[float, float]) -> None:
    with pytest.raises(ValueError, match="out of reach"):
        inverse_kinematics(xy[0], xy[1], P.a1, P.a2)
