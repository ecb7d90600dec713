"""Each control law on its own: known answers, stability on the nominal
plant, adaptation driving the error down where the paper says it should."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rehab_contracts.robot_model import RobotModel
from rehab_control.core.circle_trajectory import FootCircle
from rehab_control.core.controller_core import ControllerCore, ControllerSettings
from rehab_control.core.laws import LAWS, LawInput
from rehab_control.core.laws.admittance_pid import AdmittancePIDLaw, AdmittancePIDSettings
from rehab_control.core.laws.computed_torque import ComputedTorqueLaw, ComputedTorqueSettings
from rehab_control.core.laws.impedance import ImpedanceLaw, ImpedanceSettings
from rehab_control.core.laws.pd import PDLaw, PDSettings
from rehab_control.core.laws.pid_gravity import PIDGravityLaw, PIDGravitySettings
from rehab_control.core.laws.rbf_computed_torque import RBFComputedTorqueLaw, lyapunov_p
from rehab_control.core.laws.slotine_li_rbf import SlotineLiRBFLaw, SlotineLiRBFSettings
from rehab_hw_sim.core.simulation import PlantConfig, PlantSimulation

URDF = Path(__file__).resolve().parents[2] / "ros_ws" / "src" / "rehab_hw_sim" / "urdf"
LEG = RobotModel.from_urdf_file(URDF / "zhang2011_leg.urdf")
WRIST = URDF / "pehlivan2013_wrist.urdf"
Q = np.array([0.49, -0.99])
V = np.array([0.3, -0.2])


def x_at(q=Q, v=V, qd=None, vd=None, ad=None, tau_ext=None, dt=1e-3) -> LawInput:
    z = np.zeros(2)
    return LawInput(0.0, q, v, q if qd is None else qd, z if vd is None else vd, z if ad is None else ad, dt,
                    tau_ext)


def track_circle(law: str, seconds: float, nominal: bool, **params) -> np.ndarray:
    """|e| over a run of the leg on the circle (no patient, ideal sensors)."""
    scale = 1.0 if nominal else 0.8
    friction = 0.0 if nominal else 1.2
    circle = FootCircle()
    q0, _, _ = circle.sample(0.0)
    sim = PlantSimulation(LEG, PlantConfig(mass_scale=scale, coriolis_scale=scale, gravity_scale=scale,
                                           viscous_friction=friction, patient_share=0.0, pedal_frame="",
                                           encoder_resolution_rad=0.0, initial_positions=tuple(q0)))
    core = ControllerCore.named(LEG, law, params, ControllerSettings(compensate_voluntary=False))
    n = int(seconds * 1000)
    err = np.zeros((n, 2))
    for k in range(n):
        m = sim.measure()
        qd, vd, ad = circle.sample(k * 1e-3)
        out = core.step(k * 1e-3, 1e-3, m.q, m.v, qd, vd, ad)
        err[k] = m.q - qd
        sim.step(out.tau, None)
    return np.abs(err)


# ---------------------------------------------------------------- known answers
def test_computed_torque_is_inverse_dynamics_of_the_corrected_acceleration():
    law = ComputedTorqueLaw(LEG, ComputedTorqueSettings(kp=(16.0,), kv=(8.0,)))
    qd = Q + np.array([0.01, -0.02])
    ad = np.array([0.5, 1.0])
    a = ad - 8 * (V - 0) - 16 * (Q - qd)
    assert np.allclose(law.compute(x_at(qd=qd, ad=ad)), LEG.inverse_dynamics(Q, V, a), atol=1e-12)


def test_rbf_law_with_zero_weights_equals_computed_torque_and_p_solves_lyapunov():
    rbf = RBFComputedTorqueLaw(LEG)
    ct = ComputedTorqueLaw(LEG, ComputedTorqueSettings(kp=(16.0,), kv=(8.0,)))
    x = x_at(qd=Q + 0.01)
    assert np.allclose(rbf.compute(x), ct.compute(x), atol=1e-12)  # W starts at zero
    kp, kv = np.full(2, 16.0), np.full(2, 8.0)
    a = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.diag(kp), -np.diag(kv)]])
    p = lyapunov_p(kp, kv, 60.0)
    assert np.allclose(p @ a + a.T @ p, -60.0 * np.eye(4), atol=1e-9)
    assert np.all(np.linalg.eigvalsh(p) > 0)
    # eq. 14: a neuron at its own centre gives 1
    assert rbf.features(np.full(4, -2.0))[1] == pytest.approx(1.0)
    # the weights moved after one step (eq. 20), and stay within the bound
    assert np.any(rbf.W != 0)
    assert np.all(np.abs(rbf.W) <= rbf.weight_bound)


def test_pd_and_pid_known_answers_and_anti_windup():
    e = np.array([0.01, -0.02])
    pd = PDLaw(LEG, PDSettings(kp=(100, 50), kv=(10, 5)))
    assert np.allclose(pd.compute(x_at(qd=Q - e)), -np.array([100, 50]) * e - np.array([10, 5]) * V)
    pid = PIDGravityLaw(LEG, PIDGravitySettings(kp=(300,), ki=(0.5,), kv=(1.5,), integral_limit=(0.05,)))
    first = pid.compute(x_at(qd=Q - e))
    assert np.allclose(first, -300 * e - 0.5 * e * 1e-3 - 1.5 * V + LEG.gravity(Q))
    for _ in range(100000):  # a long constant error: the integral stops at its limit
        pid.compute(x_at(qd=Q - e))
    assert np.allclose(np.abs(pid.integral), 0.05)
    # saturation: a huge integral gain drives the output past the effort limit,
    # and the integral stops growing in that direction
    sat = PIDGravityLaw(LEG, PIDGravitySettings(kp=(0,), ki=(1e6,), kv=(0,), integral_limit=(10.0,)))
    for _ in range(50):
        sat.compute(x_at(qd=Q - np.array([1.0, 1.0]), v=np.zeros(2)))
    assert np.all(np.abs(sat.ki * sat.integral) < 2 * LEG.effort_limit + np.abs(LEG.gravity(Q)))


def test_admittance_yields_in_the_direction_of_the_push():
    law = AdmittancePIDLaw(LEG, AdmittancePIDSettings(kp=(300,), ki=(0.5,), kv=(1.5,), impedance_mass=(1.0,),
                                                    impedance_damping=(20.0,), impedance_stiffness=(100.0,)))
    none = PIDGravityLaw(LEG, PIDGravitySettings(kp=(300,), ki=(0.5,), kv=(1.5,)))
    x0 = x_at(v=np.zeros(2))
    assert np.allclose(law.compute(LawInput(**{**x0.__dict__, "tau_ext": np.zeros(2)})), none.compute(x0))
    push = np.array([5.0, -3.0])  # the limb pushes (joint-space torque of the force)
    for _ in range(2000):
        law.compute(x_at(v=np.zeros(2), tau_ext=push))
    # the shaped reference moved with the push, to the static deflection K^-1 tau
    assert np.all(np.sign(law.dq) == np.sign(push))
    assert np.allclose(law.dq, push / 100.0, rtol=0.05)


def test_impedance_yields_in_the_direction_of_the_push():
    """On the nominal plant, a constant push of the limb displaces the leg
    by Kd^-1 tau_ext in the push's direction."""
    law = ImpedanceLaw(LEG, ImpedanceSettings(impedance_mass=(2.0,), impedance_damping=(40.0,),
                                              impedance_stiffness=(200.0,)))
    sim = PlantSimulation(LEG, PlantConfig(mass_scale=1, coriolis_scale=1, gravity_scale=1, viscous_friction=0,
                                           patient_share=0, pedal_frame="", encoder_resolution_rad=0,
                                           initial_positions=tuple(Q)))
    push = np.array([4.0, -2.0])
    for k in range(4000):
        m = sim.measure()
        tau = law.compute(LawInput(k * 1e-3, m.q, m.v, Q, np.zeros(2), np.zeros(2), 1e-3, push))
        sim.step(tau + push, None)  # the limb's push acts on the plant too
    assert np.allclose(sim.q - Q, push / 200.0, rtol=0.05, atol=1e-4)


def test_slotine_li_regressor_has_the_papers_shape():
    four = RobotModel.from_urdf_string(LEG.urdf)  # any model: the shape depends on n and N only
    law = SlotineLiRBFLaw(four, SlotineLiRBFSettings(sl_rbf_count=80, sl_rbf_min=(-1, -1), sl_rbf_max=(1, 1)))
    y = law.regressor(np.zeros(2), np.ones(2), np.full(2, 2.0))
    assert y.shape == (2, 2 * 2 + 2 * 80)
    assert np.allclose(y[:, :2], np.diag([2.0, 2.0])) and np.allclose(y[:, 2:4], np.eye(2))
    assert np.allclose(y[0, 4:84], y[1, 84:]) and np.all(y[0, 84:] == 0)
    # pehlivan2013 eq. 29: θ has 2n + nN entries (4 x 328 for the RiceWrist's 4 DOF)
    assert law.regressor_width == law.theta.size == 2 * 2 + 2 * 80


def test_slotine_li_adaptation_drives_the_error_down_on_the_wrist():
    from rehab_control.core.sine_trajectory import JointSine

    nominal = RobotModel.from_urdf_file(WRIST)
    sim = PlantSimulation(nominal.with_payload("hand_load", 1.0),
                          PlantConfig(mass_scale=1, coriolis_scale=1, gravity_scale=1, viscous_friction=0.02,
                                      patient_share=0, pedal_frame="", initial_positions=(0.0,)))
    law = SlotineLiRBFLaw(nominal, SlotineLiRBFSettings(sl_lambda=(10,), sl_kd=(0.1,), sl_gamma_a=0.05, sl_gamma_v=0.05,
                                                         sl_gamma_rbf=0.5, sl_rbf_sigma=0.03))
    sine = JointSine()
    err = []
    for k in range(6000):
        m = sim.measure()
        q, qd, qdd = sine.sample(k * 1e-3)
        tau = law.compute(LawInput(k * 1e-3, m.q, m.v, q, qd, qdd, 1e-3))
        err.append(abs(m.q[0] - q[0]))
        sim.step(tau, None)
    err = np.array(err)
    assert err[4000:].max() < 0.5 * err[:1000].max()  # it learns
    assert law.theta[0] > 0  # the inertia-like parameter went positive (the load is inertia)


@pytest.mark.parametrize("law", ["computed_torque", "computed_torque_rbf", "pd_gravity", "pid_gravity",
                                 "impedance", "admittance_pid"])
def test_every_law_is_stable_on_the_nominal_plant(law):
    gains = {"pd_gravity": {"kp": [400.0], "kv": [40.0]}, "pid_gravity": {"kp": [400.0], "kv": [40.0]},
             "admittance_pid": {"kp": [400.0], "kv": [40.0]},
             "impedance": {"impedance_mass": [1.0], "impedance_damping": [40.0], "impedance_stiffness": [400.0]}}
    err = track_circle(law, 3.0, nominal=True, **gains.get(law, {}))
    assert np.all(np.isfinite(err))
    assert err[2000:].max() < 0.05, err[2000:].max()


def test_rbf_compensation_beats_plain_computed_torque_on_the_real_plant():
    plain = track_circle("computed_torque", 6.0, nominal=False)
    rbf = track_circle("computed_torque_rbf", 6.0, nominal=False)
    assert rbf[4000:].max() < 0.1 * plain[4000:].max()


def test_bad_gains_are_refused_and_the_previous_law_kept():
    core = ControllerCore(LEG, settings=ControllerSettings(compensate_voluntary=False))
    for bad in ({"kp": [float("nan")]}, {"kp": [-1.0]}, {"kp": [1.0, 2.0, 3.0]},
                {"impedance_mass": [1.0, 1.0, 1.0]}, {"impedance_mass": [0.0]}):
        with pytest.raises(ValueError):
            core.select("impedance" if "impedance_mass" in bad else "pd_gravity", bad)
        assert core.law_name == "computed_torque"
    with pytest.raises(ValueError, match="unknown law"):
        core.select("no_such_law")
    assert set(LAWS) >= {"computed_torque", "computed_torque_rbf", "pd", "pd_gravity", "pid_gravity",
                         "impedance", "admittance_pid", "slotine_li_rbf"}
