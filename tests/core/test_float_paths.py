"""The per-step paths in plain floats (issue 10) against the array forms they
replace: the same operations in the same order, so the same numbers to the
bit where the docstrings say so (RK4, eq. 1's sliding std, the PID, the
guard, the sensors' noise), and to round-off where they say that."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rehab_contracts.robot_model import RobotModel
from rehab_contracts.zhang2011_model import planar_jacobian, solve_2x2
from rehab_control.core.laws.base import LawInput
from rehab_control.core.laws.pid_gravity import PIDGravityLaw, PIDGravitySettings
from rehab_control.core.pstil.pstil_features import SlidingFeatures
from rehab_control.core.reference_guard import ReferenceGuard
from rehab_hw_sim.core.integrator import rk4_step, rk4_step_floats
from rehab_hw_sim.core.real_plant import RealPlant
from rehab_hw_sim.core.sensors import ContactForceSensor, PedalForceSensor

ROOT = Path(__file__).resolve().parents[2]
LEG = RobotModel.from_urdf_file(ROOT / "ros_ws/src/rehab_hw_sim/urdf/zhang2011_leg.urdf")


def _rk4_arrays(accel_fn, q, v, tau, dt):
    """Classical RK4 in array form (the stepper before issue 10)."""
    h = float(dt)
    k1q, k1v = v, accel_fn(q, v, tau)
    v2 = v + 0.5 * h * k1v
    k2q, k2v = v2, accel_fn(q + 0.5 * h * k1q, v2, tau)
    v3 = v + 0.5 * h * k2v
    k3q, k3v = v3, accel_fn(q + 0.5 * h * k2q, v3, tau)
    v4 = v + h * k3v
    k4q, k4v = v4, accel_fn(q + h * k3q, v4, tau)
    return (q + (h / 6.0) * (k1q + 2.0 * k2q + 2.0 * k3q + k4q),
            v + (h / 6.0) * (k1v + 2.0 * k2v + 2.0 * k3v + k4v))


def test_rk4_on_floats_is_the_array_form_to_the_bit():
    plant = RealPlant(LEG)   # zhang2011's 0.8 scales and friction
    rng = np.random.default_rng(3)
    for _ in range(200):
        q, v, tau = rng.uniform(-1, 1, 2), rng.uniform(-2, 2, 2), rng.uniform(-50, 50, 2)
        ref = _rk4_arrays(plant.acceleration, q, v, tau, 1e-3)
        held = tau.tolist()
        for got in (rk4_step(plant.acceleration, q, v, tau, 1e-3),
                    rk4_step_floats(lambda a, b, held=held: plant.acceleration_floats(a, b, held), q.tolist(),
                                    v.tolist(), 1e-3)):
            np.testing.assert_array_equal(np.asarray(got[0]), ref[0])
            np.testing.assert_array_equal(np.asarray(got[1]), ref[1])


def test_plant_acceleration_on_floats_is_the_array_expression():
    plant = RealPlant(LEG)
    rng = np.random.default_rng(4)
    for _ in range(100):
        q, v, tau = rng.uniform(-1, 1, 2), rng.uniform(-2, 2, 2), rng.uniform(-50, 50, 2)
        ref = LEG.forward_dynamics(q, v, (tau - plant.viscous_friction * v) / plant.mass_scale)
        np.testing.assert_array_equal(plant.acceleration(q, v, tau), ref)


def test_sliding_std_is_np_std_to_the_bit():
    """Against eq. 1 as it was computed before: np.std over the ring buffers side by side."""
    rng = np.random.default_rng(5)
    for n in (1, 2, 3):
        f = SlidingFeatures(n, 10)
        ep, ev = np.zeros((10, n)), np.zeros((10, n))
        for k in range(60):
            a, b = rng.normal(0, 1e-3, n) + 0.01, rng.normal(0, 1e-2, n)
            f.push(a, b)
            ep[k % 10], ev[k % 10] = a, b
            if f.full:
                both = np.std(np.hstack((ep, ev)), axis=0, ddof=1)
                got = f.features()
                np.testing.assert_array_equal(got[0], both[:n])
                np.testing.assert_array_equal(got[1], both[n:])
                np.testing.assert_array_equal(got[2], np.ptp(ep, axis=0))


def _pid_arrays(law, integral, x):
    """pan2013 eq. 5 with its anti-windup, array form (the law before issue 10)."""
    e = x.q - x.qd
    pd = -law.kp * e - law.kv * (x.v - x.vd) + law.model.gravity(x.q)
    trial = np.clip(integral + e * x.dt, -law.integral_limit, law.integral_limit)
    tau = pd - law.ki * trial
    winding = (np.abs(tau) > law.model.effort_limit) & (np.sign(tau) == np.sign(-law.ki * trial))
    integral = np.where(winding, integral, trial)
    return pd - law.ki * integral, integral


def test_pid_on_floats_is_the_array_form_to_the_bit():
    law = PIDGravityLaw(LEG, PIDGravitySettings(kp=(3000.0,), ki=(500.0,), kv=(15.0,), integral_limit=(0.2,)))   # saturates often
    integral = np.zeros(2)
    rng = np.random.default_rng(6)
    for k in range(300):
        x = LawInput(k * 1e-3, rng.uniform(-1, 0, 2), rng.uniform(-1, 1, 2), rng.uniform(-1, 0, 2),
                     rng.uniform(-1, 1, 2), np.zeros(2), 1e-3)
        ref, integral = _pid_arrays(law, integral, x)
        np.testing.assert_array_equal(law.compute(x), ref)
        np.testing.assert_array_equal(law.integral, integral)


def test_guard_on_floats_is_the_array_clip():
    lower, upper, step = np.array([-1.0, -2.0]), np.array([1.0, 0.0]), np.array([0.01, 0.02])
    guard = ReferenceGuard(lower, upper, step)
    rng = np.random.default_rng(7)
    last = None
    for _ in range(300):
        q, qd, qdd = rng.uniform(-2.5, 1.5, 2), rng.normal(size=2), rng.normal(size=2)
        target = np.clip(q, lower, upper)
        if last is not None:
            target = np.clip(target, last - step, last + step)
        hit = target != q
        got = guard.apply(q, qd, qdd)
        np.testing.assert_array_equal(got[0], target)
        np.testing.assert_array_equal(got[1], np.where(hit, 0.0, qd))
        np.testing.assert_array_equal(got[2], np.where(hit, 0.0, qdd))
        assert got[3] == bool(hit.any())
        last = target


@pytest.mark.parametrize("make", [
    lambda: PedalForceSensor(LEG, noise_std_n=0.5, bias_n=(1.0, 0.0, -2.0), seed=11),
    lambda: ContactForceSensor(LEG, "foot", noise_std_n=0.2, bias_n=(0.5, 0.5, 0.0), seed=11, static_mass_kg=1.5),
])
def test_noise_drawn_in_blocks_is_one_draw_per_reading(make):
    sensor, rng = make(), np.random.default_rng(11)
    q, tau = np.array([0.3, -0.9]), np.array([4.0, -2.0])
    for _ in range(2500):   # across block boundaries
        expected = sensor.true_force(q, tau) + sensor.bias_n - sensor._offset
        expected += rng.normal(0.0, sensor.noise_std_n, 3)
        np.testing.assert_array_equal(sensor.read(q, tau), expected)


def test_two_by_two_solve_and_pedal_force_match_lapack():
    rng = np.random.default_rng(8)
    for _ in range(200):
        m, y = rng.normal(size=(2, 2)), rng.normal(size=2)
        np.testing.assert_allclose(solve_2x2(*m.ravel(), *y), np.linalg.solve(m, y), rtol=1e-9, atol=1e-12)
    sensor = PedalForceSensor(LEG, noise_std_n=0.0)
    for q in rng.uniform([-0.6, -1.5], [0.6, -0.2], size=(50, 2)):
        tau_h = rng.uniform(-30, 30, 2)
        f_h = np.linalg.lstsq(LEG.planar_jacobian(q, "foot").T, tau_h, rcond=None)[0]
        np.testing.assert_allclose(sensor.voluntary_force(q, tau_h), f_h, rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(LEG.planar_jacobian(q, "foot"), planar_jacobian(q, 0.42, 0.41), atol=1e-12)


def test_robot_model_results_are_fresh_arrays():
    """No copies are made of Pinocchio's results: a later call must still not change an earlier one."""
    q, v, a = np.array([0.3, -0.9]), np.array([0.1, 0.2]), np.array([1.0, -1.0])
    calls = [lambda s: LEG.forward_dynamics(s * q, v, a), lambda s: LEG.inverse_dynamics(s * q, v, a),
             lambda s: LEG.gravity(s * q), lambda s: LEG.nonlinear_effects(s * q, v),
             lambda s: LEG.mass_matrix(s * q), lambda s: LEG.frame_jacobian(s * q, "foot"),
             lambda s: LEG.planar_jacobian(s * q, "foot")]
    for call in calls:
        first = call(1.0)
        kept = first.copy()
        call(0.5)
        np.testing.assert_array_equal(first, kept)


def test_encoder_on_floats_is_np_round_also_for_inf_and_nan():
    from rehab_hw_sim.core.sensors import Encoder

    res = 2 * np.pi / 2**17
    q = np.concatenate((np.random.default_rng(9).uniform(-3, 3, 500), [np.inf, -np.inf, np.nan, 0.5 * res, 1.5 * res]))
    np.testing.assert_array_equal(Encoder(res).read(q), np.round(q / res) * res)


def test_singular_two_by_two_raises_value_error_as_lapack():
    with pytest.raises(ValueError):
        solve_2x2(1.0, 2.0, 2.0, 4.0, 1.0, 1.0)
