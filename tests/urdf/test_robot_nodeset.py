"""The generic node set of `rehab up/sim --robot`: start pose, via points,
neutral plant, gains from the robot's mass matrix; the public robots track
in-process with the defaults; `rehab sim` reports what happened."""
from __future__ import annotations

import json
import math
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest
from urdf_robots import ROBOTS, robot_path, robot_uri, without

from rehab_contracts.robot_model import RobotModel
from rehab_tools.commands.sim import first_non_finite, summary_of
from rehab_tools.inprocess import run_inprocess
from rehab_tools.nodeset import NodeSetError
from rehab_tools.robot_nodeset import RobotExercise, gains, robot_nodeset


def _rehab(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "rehab_tools.cli", *args], capture_output=True, text=True,
                          timeout=600)


def test_the_set_is_neutral_starts_inside_the_limits_and_moves_every_joint():
    ns, plan = robot_nodeset(robot_uri("panda"))
    m = plan.model
    plant = ns.node("plant").parameters
    assert (plant["mass_scale"], plant["coriolis_scale"], plant["gravity_scale"]) == (1.0, 1.0, 1.0)
    assert plant["viscous_friction"] == 0.0 and plant["patient_share"] == 0.0 and plant["pedal_frame"] == ""
    assert ns.node("controller").parameters["wrench_topic"] == ""
    # the URDF's zero, moved inside the limits where it is outside (joint 4: [-3.07, -0.07])
    assert np.all(plan.q0 > m.lower) and np.all(plan.q0 < m.upper)
    assert plan.q0[0] == 0.0 and plan.q0[3] < -0.0698
    moved = np.ptp(plan.via_points, axis=0)
    assert np.all(moved > 0), moved
    assert np.all(plan.via_points >= m.lower) and np.all(plan.via_points <= m.upper)
    assert plan.via_points[0] == pytest.approx(plan.via_points[-1])
    assert "robot_state" in ns.processes["loop"]


def test_joints_and_start_pose_options():
    ns, plan = robot_nodeset(robot_uri("ur5"), joints=["elbow_joint"], start=[0, -1.2, 1.0, 0, 0, 0])
    assert plan.q0.tolist() == [0, -1.2, 1.0, 0, 0, 0]
    moved = np.ptp(plan.via_points, axis=0)
    assert moved[2] > 0 and np.all(np.delete(moved, 2) == 0)
    with pytest.raises(NodeSetError, match="no joint wrist_9"):
        robot_nodeset(robot_uri("ur5"), joints=["wrist_9"])
    with pytest.raises(NodeSetError, match="elbow_joint=4"):
        robot_nodeset(robot_uri("ur5"), start=[0, 0, 4.0, 0, 0, 0])


def test_exercise_and_fill_settings_are_checked():
    from rehab_contracts.urdf_description import LimitFill
    from rehab_tools.robot_nodeset import parse_settings

    assert parse_settings(["bandwidth_hz=2", "law=pd"]).bandwidth_hz == 2.0
    assert parse_settings(["effort_min=5"], LimitFill).effort_min == 5.0
    with pytest.raises(NodeSetError, match="bandwidth_hz=500"):
        parse_settings(["bandwidth_hz=500"])
    with pytest.raises(NodeSetError, match="not one of"):
        parse_settings(["law=slotine"])
    with pytest.raises(NodeSetError, match="NAME one of"):
        parse_settings(["gain=3"])


def test_pd_gains_scale_with_the_joint_inertias():
    light = RobotModel.from_urdf_file(robot_path("twodofs"))
    heavy = RobotModel.from_urdf_file(robot_path("ur5"))
    s = RobotExercise(law="pd_gravity", bandwidth_hz=2.0, damping_ratio=1.0)
    for m in (light, heavy):
        q0 = m.neutral()
        kp, kv = gains(m, q0, s)
        inertia = np.diag(m.mass_matrix(q0))
        w = 2 * math.pi * 2.0
        assert kp == pytest.approx(w * w * inertia) and kv == pytest.approx(2 * w * inertia)
    ct_kp, ct_kv = gains(heavy, heavy.neutral(), RobotExercise(bandwidth_hz=2.0))
    assert ct_kp == pytest.approx([(4 * math.pi) ** 2] * 6) and ct_kv == pytest.approx([8 * math.pi] * 6)


@pytest.mark.parametrize("robot", sorted(ROBOTS))
@pytest.mark.parametrize("law, bound", [("computed_torque", 0.002), ("pd_gravity", 0.05)])
def test_the_public_robots_track_with_the_defaults(robot, law, bound):
    """2.1 kg (TwoDofs) to 21 kg (UR5), the same defaults: every joint follows
    its 0.3 rad (finger: 0.02 m) excursions, no safety event, no saturation."""
    ns, plan = robot_nodeset(robot_uri(robot), exercise=RobotExercise(law=law))
    run = run_inprocess(ns)
    assert first_non_finite(run) is None
    res = summary_of(run, ns.name, float(plan.times_s[-1]))
    assert res["faults"] == 0, res["safety_events"]
    mae = np.array([res["per_joint"][j]["mae_rad"] for j in run.joint_names])
    assert np.all(mae < bound), dict(zip(run.joint_names, mae, strict=True))
    # the excursion is really made: the reference moves each joint by its planned amount
    assert np.ptp(run.qd, axis=0) == pytest.approx(np.ptp(plan.via_points, axis=0), rel=1e-3, abs=1e-9)
    peak = np.max(np.abs(run.tau_applied), axis=0)
    assert np.all(peak < plan.model.effort_limit)


def test_sim_reports_the_safety_events_and_the_applied_torque():
    """TwoDofs with an overspeed limit its plan exceeds: the run's own safe
    hold is a fault; the torque figures are what the plant applied (saturated)."""
    out = _rehab("sim", "--robot", str(robot_path("twodofs")), "--set", "plant.velocity_limits=[0.05,0.05]",
                 "--set", "plant.effort_limits=[0.02,0.02]", "--json")
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    assert res["faults"] >= 1
    assert any("safe hold" in e["event"] and "overspeed" in e["event"] for e in res["safety_events"])
    assert res["torque_source"].endswith("(applied)")
    assert max(v["mat_nm"] for v in res["per_joint"].values()) <= 0.02 + 1e-12
    text = _rehab("sim", "--robot", str(robot_path("twodofs")), "--set", "plant.velocity_limits=[0.05,0.05]",
                  "--set", "plant.effort_limits=[0.02,0.02]")     # the same run, as text
    assert f"faults {res['faults']}" in text.stdout and "safety event at t =" in text.stdout


def test_the_safe_hold_is_stable_on_a_light_wrist():
    """UR5 forced into its safe hold (overspeed at 0.05 rad/s): with the hold
    gains the generic set gives it the 0.017 kg m² wrist holds still; and so
    it does under the old fixed gains for a 15 kg thigh (2000 N m/rad, 100 N m
    s/rad), which chattered at its 28 N m limit before the hold took its gains
    from the inertia at the pose (they are now only ceilings)."""
    over = ["plant.velocity_limits=[0.05,0.05,0.05,0.05,0.05,0.05]"]
    ns, plan = robot_nodeset(robot_uri("ur5"))
    run = run_inprocess(ns, 3.0, over)
    assert any("safe hold" in what for _, what in run.extras["safety_events"])
    late = run.t[:-1] > 1.0
    assert np.max(np.abs(run.tau_applied[late, 5])) < 0.1 * plan.model.effort_limit[5]
    # it settles (slowly on the heavy shoulder: one kd for all joints, bounded by the light wrist)
    speed = np.max(np.abs(run.v), axis=1)
    assert np.max(speed[run.t > 2.5]) < 0.5 * np.max(speed[(run.t > 0.5) & (run.t < 1.0)])
    ns, _ = robot_nodeset(robot_uri("ur5"))
    stiff = run_inprocess(ns, 3.0, over + ["plant.hold_kp=2000", "plant.hold_kd=100"])
    assert np.max(np.abs(stiff.tau_applied[late, 5])) < 0.1 * plan.model.effort_limit[5]


def test_sim_refuses_a_massless_link_in_one_line(tmp_path):
    xml = robot_path("twodofs").read_text()
    at = xml.index('<link name="Link2"')
    bad = xml[:at] + without(xml[at:], r"<inertial>.*?</inertial>")
    f = tmp_path / "massless.urdf"
    f.write_text(bad)
    out = _rehab("sim", "--robot", str(f))
    assert out.returncode == 2
    assert "Traceback" not in out.stderr
    assert "joint 'J2' moves no inertia: link 'Link2'" in out.stderr


def test_a_non_finite_state_is_found_with_its_joint_and_time():
    t = np.arange(5) * 0.001
    q = np.zeros((5, 2))
    q[3, 1] = np.nan
    run = SimpleNamespace(t=t, q=q, v=np.zeros((5, 2)), joint_names=["a", "b"])
    assert first_non_finite(run) == (pytest.approx(0.003), "b")
    run.q[3, 1] = 0.0
    assert first_non_finite(run) is None
