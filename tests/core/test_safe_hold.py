"""The plant's safe hold on robots of very different mass (issue 19): derived
from the robot's model, it stops a moving limb without a torque step and
holds it at rest within the joint's own limits, with no limit cycle; a
clipped hold torque is counted; a hold that cannot hold escalates to a
category-0 stop; a reset hands the torque back no faster than the limb stays
slow; a non-finite state is the plant's own fault, in the safe state.

Every robot runs in the simulated plant (the real plant 20 % off the nominal
model, viscous friction, as zhang2011), driven by a velocity-tracking
command until the commands stop and the watchdog trips."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from rehab_contracts.codes import SafetyState
from rehab_contracts.hardware_interface import HardwareFault
from rehab_contracts.robot_model import RobotModel
from rehab_hw_sim.core.safety_layer import SafetyLayer, SafetyLimits
from rehab_hw_sim.core.simulation import PlantConfig, PlantSimulation

URDF = Path(__file__).resolve().parents[2] / "ros_ws/src/rehab_hw_sim/urdf"
DT = 0.001


def two_link_urdf(name: str, mass_kg: float, length_m: float, effort_nm: float, velocity_rps: float) -> str:
    """A planar 2-link arm of uniform rods in the vertical x-z plane (as
    zhang2011_leg.urdf), both links `mass_kg` and `length_m`."""
    inertia = mass_kg * length_m ** 2 / 12.0

    def link(n: str) -> str:
        return (f'<link name="{n}"><inertial><origin xyz="{length_m / 2} 0 0"/><mass value="{mass_kg}"/>'
                f'<inertia ixx="{1e-6 * inertia}" ixy="0" ixz="0" iyy="{inertia}" iyz="0" izz="{inertia}"/>'
                f'</inertial></link>')

    def joint(n: str, parent: str, child: str, x: float) -> str:
        return (f'<joint name="{n}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
                f'<origin xyz="{x} 0 0"/><axis xyz="0 -1 0"/>'
                f'<limit lower="-2.5" upper="2.5" effort="{effort_nm}" velocity="{velocity_rps}"/></joint>')

    return (f'<?xml version="1.0"?><robot name="{name}"><link name="base_link"/>{link("l1")}{link("l2")}'
            f'<link name="tip"/>{joint("j1", "base_link", "l1", 0.0)}{joint("j2", "l1", "l2", length_m)}'
            f'<joint name="tip_fixed" type="fixed"><parent link="l2"/><child link="tip"/>'
            f'<origin xyz="{length_m} 0 0"/></joint></robot>')


# A light robot like example-robot-data's TwoDofs (0.1 kg links; ±30 N m, 1 rad/s as in the issue)
# and a heavy one (60 kg links of 0.8 m: 1000 times the light robot's mass).
LIGHT = two_link_urdf("light_two_dofs", 0.1, 0.2, 30.0, 1.0)
HEAVY = two_link_urdf("heavy_arm", 60.0, 0.8, 3000.0, 2.0)
ROBOTS = {   # URDF, the plant's settings (zhang2011's viscous friction of 1.2 N m s/rad suits a leg, not 0.1 kg links)
    "zhang2011_leg": ((URDF / "zhang2011_leg.urdf").read_text(), {}),
    "pehlivan2013_wrist": ((URDF / "pehlivan2013_wrist.urdf").read_text(), {}),
    "physiotherobot": ((URDF / "physiotherobot.urdf").read_text(), {}),
    "light_two_dofs": (LIGHT, {"viscous_friction": 0.01}),
    "heavy_arm": (HEAVY, {}),
}


def plant(urdf: str, **overrides) -> PlantSimulation:
    model = RobotModel.from_urdf_string(urdf)
    q0 = model.lower + 0.3 * (model.upper - model.lower)
    cfg = PlantConfig(dt=DT, pedal_frame="", patient_share=0.0, initial_positions=tuple(q0), **overrides)
    return PlantSimulation(model, cfg)


def drive(sim: PlantSimulation, speed_share: float = 0.5) -> np.ndarray:
    """A velocity-tracking command on the nominal model toward the range's
    middle at `speed_share` of each joint's limit (at most a quarter range per
    0.4 s), within the effort limits."""
    m = sim.model
    lim = sim.safety.limits
    v_des = np.minimum(speed_share * lim.velocity, 0.25 * (m.upper - m.lower) / 0.4)
    a = 40.0 * (v_des - sim.v)
    tau = m.gravity(sim.q) + m.mass_matrix(sim.q) @ a + sim.config.viscous_friction * v_des
    return np.clip(tau, -0.9 * lim.effort, 0.9 * lim.effort)


def run_hold(sim: PlantSimulation, drive_s: float = 0.4, hold_s: float = 3.0):
    """Drive for `drive_s`, then the commander is lost (as the plant node's
    commander_lost: safe hold at once) and sends nothing. Returns (applied
    torques, velocities) per step and the step the hold began."""
    tau, vel = [], []
    n_drive = int(drive_s / DT)
    for k in range(n_drive + int(hold_s / DT)):
        if k == n_drive:
            sim.safety.enter_safe_hold(sim.t, sim.q, "commander lost (test)", sim.v)
        sim.step(drive(sim) if k < n_drive else None, None)
        tau.append(sim.effort.copy())
        vel.append(sim.v.copy())
    return np.array(tau), np.array(vel), n_drive


@pytest.mark.parametrize("robot", list(ROBOTS))
def test_the_hold_stops_and_holds_any_robot_within_its_limits(robot):
    urdf, settings = ROBOTS[robot]
    sim = plant(urdf, **settings)
    lim = sim.safety.limits
    tau, vel, k = run_hold(sim)
    moving = np.abs(vel[k - 1])
    hold_tau, hold_v = tau[k:], vel[k:]
    entry_step = np.abs(np.diff(tau[k - 1:k + 200], axis=0)).max(axis=0)
    drive_step = np.abs(np.diff(tau[k - 200:k], axis=0)).max(axis=0)
    last_s = hold_tau[-1000:]
    gains = sim.safety.hold_gains
    assert gains is not None, sim.safety.reason
    print(f"\n{robot}: moving at {moving} rad/s ({moving / lim.velocity} of the limit); hold kp {gains.kp} "
          f"kd {gains.kd}; largest torque change per period entering the hold {entry_step} N m (driving "
          f"{drive_step}); peak |qdot| in the hold {np.abs(hold_v).max(axis=0)} rad/s; clipped hold torques "
          f"{sim.safety.hold_saturations}; torque spread over the last second {np.ptp(last_s, axis=0)} N m; "
          f"|qdot| at the end {np.abs(hold_v[-1])}")
    assert np.max(moving / lim.velocity) > 0.2                 # the hold began with the limb moving
    assert sim.safety.state == SafetyState.SAFE_HOLD, sim.safety.reason   # no escalation needed
    assert sim.safety.hold_saturations == 0 and np.all(np.abs(hold_tau) <= lim.effort)
    # the blend from the commander's last torque may carry the joint on a little, never near its limit
    # (and the coupling: one joint's stop pushes the next), never near the limit
    peak_share = np.abs(hold_v).max(axis=0) / lim.velocity
    assert np.all(peak_share <= min(np.max(moving / lim.velocity) + 0.2, 0.9)), peak_share
    # no torque step: entering moves the torque no more per period than 5 % of the effort limit
    # (the zhang2011 leg's knee stepped by 67 N m of 200 in one period before)
    assert np.all(entry_step <= 0.05 * lim.effort), entry_step
    # at rest, no limit cycle: the torque settles, the joints stop
    assert np.all(np.abs(hold_v[-1]) < 1e-3 * lim.velocity)
    assert np.all(np.ptp(last_s, axis=0) < 1e-3 * lim.effort)


def test_the_fixed_stiff_hold_on_the_light_robot_escalates():
    """What the issue found: the old fixed gains (2000 N m/rad, 100 N m s/rad,
    no inertia model) on the light robot were a limit cycle for the whole
    session; such a hold now oversteps the speed limit within a few periods
    and escalates. The model-derived hold is the test above."""
    sim = plant(LIGHT, hold_kp=2000.0, hold_kd=100.0, viscous_friction=0.01)
    sim.safety.mass_matrix = None      # the fixed gains, as before
    tau, vel, k = run_hold(sim, hold_s=1.0)
    lim = sim.safety.limits
    at_limit = np.mean(np.any(np.isclose(np.abs(tau[k:]), lim.effort), axis=1))
    print(f"\nfixed gains on the light robot: {at_limit:.0%} of hold steps at the effort limit, "
          f"peak {np.abs(vel[k:]).max():.1f} rad/s; state {sim.safety.state.name}: {sim.safety.reason}")
    # now escalated (torque off, brakes on) instead of cycling for the whole session
    assert sim.safety.state == SafetyState.ESTOP and "category-0" in sim.safety.reason
    assert "overspeed during the safe hold" in sim.safety.reason and sim.safety.escalations == 1


def test_a_hold_that_cannot_hold_escalates_to_a_category_0_stop():
    """Gravity beyond the effort limit (a 5 kg arm on 2 N m motors): the hold
    torque is clipped, counted, and after hold_saturation_s the brakes go on."""
    sim = plant(two_link_urdf("weak", 5.0, 0.4, 2.0, 10.0))
    sim.step(None, None)
    sim.safety.enter_safe_hold(sim.t, sim.q, "test")
    steps = 0
    while sim.safety.state == SafetyState.SAFE_HOLD and steps < 1000:
        sim.step(None, None)
        steps += 1
    s = sim.safety
    assert s.state == SafetyState.ESTOP, s.reason
    assert s.reason.startswith("category-0 stop (torque off, brakes on)") and "effort limit" in s.reason
    assert "the hold was for: test" in s.reason
    assert s.hold_saturations >= s.limits.hold_saturation_s / DT - 1 and s.escalations == 1
    assert steps <= s.limits.hold_saturation_s / DT + 2
    sim.step(None, None)
    assert np.all(sim.effort == 0.0) and np.all(sim.v == 0.0)     # torque off, brakes on


def test_overspeed_during_the_hold_escalates():
    n = 2
    layer = SafetyLayer(SafetyLimits(np.full(n, 30.0), np.full(n, -3.0), np.full(n, 3.0), np.full(n, 1.0)),
                        gravity=lambda q: np.zeros(n), mass_matrix=lambda q: 0.01 * np.eye(n))
    q = np.zeros(n)
    layer.apply(0.0, q, np.array([0.5, 0.0]), np.zeros(n))
    layer.enter_safe_hold(0.001, q, "test", np.array([0.5, 0.0]))
    layer.apply(0.002, q, np.array([1.05, 0.0]), None)    # past the limit, within the margin: the hold goes on
    assert layer.state == SafetyState.SAFE_HOLD
    _, brakes = layer.apply(0.003, q, np.array([1.2, 0.0]), None)
    assert brakes and layer.state == SafetyState.ESTOP
    assert "overspeed during the safe hold on joint(s) 0" in layer.reason and layer.counters["escalations"] == 1


def test_reset_hands_the_torque_back_while_the_limb_stays_slow():
    """The leg held, then reset while the commander asks for a stiff PD to a
    point 0.6 rad away (a commander that restarted elsewhere): during the
    ramp the knee stays well inside its speed limit (the ramp goes back while
    it is faster than reset_speed_share of it) and the torque moves in small
    steps. Without that governor the knee reached its limit: overspeed, safe
    hold, a 100 N m step."""
    sim = plant(ROBOTS["zhang2011_leg"][0])
    tau, vel, k = run_hold(sim, hold_s=1.0)
    lim = sim.safety.limits
    sim.safety.reset(sim.t, sim.q)
    target = sim.q + np.array([0.0, 0.6]) * np.sign(sim.model.upper + sim.model.lower - 2 * sim.q)
    peak_v, taus = np.zeros(2), [sim.effort.copy()]
    ramp_steps = int(lim.reset_ramp_s / DT)
    for _ in range(ramp_steps):
        cmd = sim.model.gravity(sim.q) + 2000.0 * (target - sim.q) - 60.0 * sim.v
        sim.step(np.clip(cmd, -lim.effort, lim.effort), None)
        peak_v = np.maximum(peak_v, np.abs(sim.v))
        taus.append(sim.effort.copy())
    step = np.abs(np.diff(np.array(taus), axis=0)).max(axis=0)
    print(f"\nreset toward a point 0.6 rad away: peak |qdot| during the {lim.reset_ramp_s} s ramp {peak_v} rad/s "
          f"(limit {lim.velocity}); command share at its end {sim.safety.ramp_share:.2f}; largest torque "
          f"change per period {step} N m")
    assert sim.safety.state == SafetyState.OK
    assert np.all(peak_v <= (lim.reset_speed_share + 0.2) * lim.velocity), peak_v
    assert np.all(step <= 0.02 * lim.effort), step


def test_a_non_finite_state_is_the_plants_own_fault_in_the_safe_state():
    sim = plant(ROBOTS["zhang2011_leg"][0])
    for _ in range(100):
        sim.step(drive(sim), None)
    q_before = sim.q.copy()
    sim.plant.acceleration_floats = lambda q, v, tau: [math.nan] * len(q)   # the dynamics break
    with pytest.raises(HardwareFault) as err:
        sim.step(drive(sim), None)
    assert err.value.component == "plant" and str(err.value).startswith("plant: non-finite state")
    s = sim.safety
    assert s.state == SafetyState.ESTOP and s.reason == str(err.value)
    assert "commander" in s.reason and "not the commander's" in s.reason
    assert np.array_equal(sim.q, q_before) and np.all(sim.v == 0.0) and sim.step_index == 101
    for _ in range(10):                    # braked: no more dynamics, the state stays finite
        sim.step(drive(sim), None)
    m = sim.measure()
    assert np.all(np.isfinite(m.q)) and np.all(np.isfinite(m.v)) and m.brakes
