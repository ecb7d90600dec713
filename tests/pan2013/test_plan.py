"""Plans: conversion, every rejection (unreachable via points, zero or
negative durations, NaN, the step ceiling of pehlivan2013 eq. 11), and the
plan stream (hold before/after, guard, repetitions)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from pan2013_helpers import ARM_URDF

from rehab_contracts.codes import METHOD_CODES, Method
from rehab_contracts.robot_model import RobotModel
from rehab_control.core.interpolation.plan import PlanError, make_plan
from rehab_control.core.interpolation.plan_stream import PlanSettings, PlanSource, PlanStream
from rehab_control.core.reference_guard import ReferenceGuard
from rehab_control.core.reference_stream import build_stream

J = ["wam_j3"]
DT = 0.001


def guard(vmax=3.0):
    return ReferenceGuard(np.array([-2.74]), np.array([2.74]), np.array([vmax * DT]))


def plan(method="lspb", **kw):
    args = dict(positions=[[-0.45], [0.45], [-0.45]], times=[0.0, 2.0, 4.0], method=method, blend_time_s=0.4)
    args.update(kw)
    return make_plan(J, J, **args)


def test_speed_gives_the_durations_and_repetitions_expand():
    p = make_plan(J, J, [[0.0], [0.5], [0.0]], speed=0.25, repetitions=3)
    np.testing.assert_allclose(p.times, [0, 2, 4, 6, 8, 10, 12])
    assert p.rep_duration_s == 4.0 and p.positions.shape == (7, 1)


@pytest.mark.parametrize("kw, match", [
    (dict(positions=[[0.0], [math.nan]]), "NaN"),
    (dict(positions=[[0.0], [0.2]], times=[0.0, math.inf]), "NaN or inf"),
    (dict(positions=[[0.0], [0.2], [0.1]], times=[0.0, 1.0, 1.0]), "zero or negative duration"),
    (dict(positions=[[0.0], [0.2], [0.1]], times=[0.0, 2.0, 1.0]), "zero or negative duration"),
    (dict(positions=[[0.0], [0.2]], times=[0.0, 0.0]), "neither waypoint times nor a speed"),
    (dict(positions=[[0.0]], times=[0.0]), "at least two"),
    (dict(positions=[[0.0], [0.2]], times=[-1.0, 1.0]), "negative"),
    (dict(positions=[[0.0], [0.2]], times=[0.0, 1.0], repetitions=2), "end where it starts"),
    (dict(positions=[[0.0, 1.0], [0.2, 1.0]], times=[0.0, 1.0]), "positions"),
    (dict(positions=[[0.0], [0.2]], times=[0.0, 1.0], method="spiral"), "unknown method"),
])
def test_bad_plans_are_rejected_with_the_reason(kw, match):
    args = dict(positions=[[0.0], [0.2]], times=[0.0, 1.0])
    args.update(kw)
    with pytest.raises(PlanError, match=match):
        make_plan(J, J, **args)


def test_unknown_joints_are_rejected():
    with pytest.raises(PlanError, match="do not match"):
        make_plan(["elbow"], J, [[0.0], [0.1]], [0.0, 1.0])


def test_unreachable_via_points_and_rom_are_rejected():
    with pytest.raises(PlanError, match="unreachable"):
        PlanStream(plan(positions=[[0.0], [3.0], [0.0]]), guard(), DT)
    with pytest.raises(PlanError, match="unreachable"):
        PlanStream(plan(rom_min=[-0.3], rom_max=[0.3]), guard(), DT)


def test_a_plan_faster_than_the_step_ceiling_is_rejected():
    # 0.9 rad in 2 s with 0.4 s blends: the line runs at 0.9 / (2 - 0.2) = 0.5 rad/s
    PlanStream(plan(), guard(0.51), DT)
    with pytest.raises(PlanError, match="eq. 11"):
        PlanStream(plan(), guard(0.49), DT)


def test_a_spline_that_overshoots_the_limits_is_rejected():
    g = ReferenceGuard(np.array([-0.46]), np.array([0.46]), np.array([3.0 * DT]))
    p = make_plan(J, J, [[-0.45], [0.45], [-0.45], [0.45]], [0.0, 1.0, 1.2, 3.0], method="cubic")
    with pytest.raises(PlanError, match="outside"):
        PlanStream(p, g, DT)


def test_stream_holds_before_and_after_and_follows_the_method():
    s = PlanStream(plan("linear"), guard(1000.0), DT, start_step=100)   # no step ceiling: sample anywhere
    before = s.sample(50)
    assert before.method == Method.HOLD and before.q[0] == -0.45 and before.qd[0] == 0.0
    mid = s.sample(100 + 1000)
    assert mid.method == METHOD_CODES["linear"] and mid.q[0] == pytest.approx(0.0, abs=1e-12)
    assert mid.qd[0] == pytest.approx(0.45)
    end = s.sample(100 + 4000)
    assert end.q[0] == pytest.approx(-0.45)
    after = s.sample(100 + 4001)
    assert after.method == Method.HOLD and after.q[0] == pytest.approx(-0.45) and after.qd[0] == 0.0


def test_pulse_linear_stream_uses_the_actual_position():
    s = PlanStream(plan("pulse_linear"), guard(), DT)
    r = s.sample(1000, q_actual=np.array([-0.1]))      # linear point 0.0, limb behind: pushed ahead by delta
    assert r.q[0] == pytest.approx(0.9 / 2000)
    assert r.method == METHOD_CODES["pulse_linear"]


def test_guard_clamps_a_jump_and_counts_it():
    g = guard()
    g.apply(np.array([0.0]), np.zeros(1), np.zeros(1))
    s = PlanStream(plan("linear"), g, DT)
    r = s.sample(0)    # the plan starts at -0.45: 0.45 rad away from the guard's last sample
    assert r.clamped and g.clamps == 1 and r.q[0] == pytest.approx(-0.003)


def test_repetition_counter():
    p = make_plan(J, J, [[0.0], [0.3], [0.0]], [0.0, 1.0, 2.0], method="lspb", blend_time_s=0.2, repetitions=2)
    s = PlanStream(p, guard(), DT)
    assert s.sample(500).repetition == 0 and s.sample(2500).repetition == 1


def test_plan_source_holds_until_a_plan_and_keeps_the_last_safe_one():
    src = PlanSource(guard(), DT, PlanSettings())
    r = src.sample(0, q_actual=np.array([0.1]))
    assert r.method == Method.HOLD and r.q[0] == pytest.approx(0.1)
    src.set_plan(plan("lspb", positions=[[0.1], [0.4], [0.1]]), 1)
    with pytest.raises(PlanError):
        src.set_plan(plan("lspb", positions=[[0.1], [9.0], [0.1]]), 2)
    assert src.plan.positions[1, 0] == 0.4
    assert src.sample(1001).method == METHOD_CODES["lspb"]


def test_build_stream_from_the_interpolators_parameters():
    from rehab_control.interpolator_node import PARAMETERS

    model = RobotModel.from_urdf_file(ARM_URDF)
    p = {x.name: x.default for x in PARAMETERS}
    p.update(source="plan", method="quintic", plan_positions=[-0.45, 0.45, -0.45], plan_times_s=[0.0, 3.0, 6.0])
    s = build_stream(model, p, DT)
    assert s.plan.method == "quintic" and s.sample(3000).q[0] == pytest.approx(0.45)
    p["plan_positions"] = [-0.45, 5.0, -0.45]
    with pytest.raises(ValueError, match="unreachable"):
        build_stream(model, p, DT)
