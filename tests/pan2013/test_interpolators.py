"""LSPB, linear, pulse linear (pan2013 eq. 3), cubic and quintic splines
against hand-computed points, and the continuity each promises."""
from __future__ import annotations

import numpy as np
import pytest

from rehab_control.core.interpolation.linear import linear
from rehab_control.core.interpolation.lspb import lspb
from rehab_control.core.interpolation.plan import PlanError
from rehab_control.core.interpolation.pulse_linear import PulseLinear
from rehab_control.core.interpolation.splines import cubic, heuristic_velocities, quintic

EPS = 1e-7


def col(x):
    return np.asarray(x, dtype=float).reshape(-1, 1)


def jumps(traj, knots, h=1e-9):
    """|f(t+h) - f(t-h)| of position, velocity, acceleration at each knot."""
    lo = traj.evaluate(np.asarray(knots) - h)
    hi = traj.evaluate(np.asarray(knots) + h)
    return [np.max(np.abs(b - a)) for a, b in zip(lo, hi, strict=False)]


def test_lspb_two_points_is_spongs():
    # q0 = 0 -> qf = 1 in 2 s, blend 0.5 s: V = 1/(2 - 0.5) = 2/3, a = V/tb = 4/3
    tr = lspb(np.array([0.0, 2.0]), col([0.0, 1.0]), blend_time=0.5)
    q, qd, qdd = tr.evaluate(np.array([0.0, 0.25, 0.5, 1.0, 1.75, 2.0]))
    a, v = 4.0 / 3.0, 2.0 / 3.0
    np.testing.assert_allclose(q[:, 0], [0.0, 0.5 * a * 0.25 ** 2, 0.5 * a * 0.25, 0.5, 1 - 0.5 * a * 0.25 ** 2, 1.0],
                               atol=1e-12)
    np.testing.assert_allclose(qd[:, 0], [0.0, a * 0.25, v, v, a * 0.25, 0.0], atol=1e-12)
    np.testing.assert_allclose(qdd[[1, 3, 4], 0], [a, 0.0, -a], atol=1e-12)


def test_lspb_via_points_by_hand():
    # 0 -> 1 -> 0 at t = 0, 2, 4 with blends of 0.5 s (Craig's end treatment):
    # v0 = 1 / (2 - 0.25) = 4/7, v1 = -4/7; the interior blend is centred on t = 2.
    tr = lspb(np.array([0.0, 2.0, 4.0]), col([0.0, 1.0, 0.0]), blend_time=0.5)
    v = 4.0 / 7.0
    q, qd, qdd = tr.evaluate(np.array([0.5, 1.0, 1.75, 2.0, 2.25, 3.0, 4.0]))
    np.testing.assert_allclose(qd[[0, 1, 2], 0], [v, v, v], atol=1e-12)
    np.testing.assert_allclose(q[1, 0], v * (1.0 - 0.25), atol=1e-12)        # line through (2, 1)
    np.testing.assert_allclose(q[3, 0], 1.0 - 2 * v * 0.5 / 8, atol=1e-12)   # within |dv| tb / 8 of the via point
    np.testing.assert_allclose(qd[3, 0], 0.0, atol=1e-12)
    np.testing.assert_allclose(qdd[3, 0], -2 * v / 0.5, atol=1e-12)
    np.testing.assert_allclose(qd[5, 0], -v, atol=1e-12)
    np.testing.assert_allclose([q[6, 0], qd[6, 0]], [0.0, 0.0], atol=1e-12)


def test_lspb_is_c1_with_piecewise_constant_acceleration():
    times = np.array([0.0, 1.5, 3.0, 4.2, 6.0])
    pos = np.array([[-0.45, 0.2], [0.45, -0.3], [-0.1, 0.5], [0.3, 0.5], [-0.45, 0.0]])
    tr = lspb(times, pos, blend_time=0.4)
    knots = np.concatenate([p.x for p in tr.polys])
    dq, dqd, _ = jumps(tr, knots[(knots > 0) & (knots < 6)])
    assert dq < 1e-8 and dqd < 1e-6
    _, qd, qdd = tr.evaluate(np.linspace(0, 6, 6001))
    assert np.all(np.abs(qd[[0, -1]]) < 1e-12)
    # each piece has a constant acceleration: few distinct values
    assert len(np.unique(np.round(qdd[:, 0], 9))) <= 2 * len(times) + 1


def test_lspb_from_an_acceleration_uses_craigs_blend_times():
    # 0 -> 1 in 2 s with |a| = 2: Spong's tb = (T - sqrt(T^2 - 4 dq/a)) / 2
    tr = lspb(np.array([0.0, 2.0]), col([0.0, 1.0]), acceleration=2.0)
    tb = (2.0 - np.sqrt(4.0 - 2.0)) / 2
    _, qd, qdd = tr.evaluate(np.array([tb / 2, 1.0]))
    assert qdd[0, 0] == pytest.approx(2.0)
    assert qd[1, 0] == pytest.approx(2.0 * tb)
    with pytest.raises(PlanError, match="too low"):
        lspb(np.array([0.0, 1.0]), col([0.0, 1.0]), acceleration=1.0)


def test_lspb_rejects_blends_that_do_not_fit():
    with pytest.raises(PlanError, match="half"):
        lspb(np.array([0.0, 1.0]), col([0.0, 1.0]), blend_time=0.6)
    with pytest.raises(PlanError, match="blends of segment"):
        lspb(np.array([0.0, 1.0, 2.0]), col([0.0, 1.0, 0.0]), blend_time=0.8)


def test_linear_by_hand_and_velocity_steps():
    tr = linear(np.array([0.0, 2.0, 3.0]), col([0.0, 1.0, -1.0]))
    q, qd, qdd = tr.evaluate(np.array([0.5, 1.999, 2.5, 3.0]))
    np.testing.assert_allclose(q[:, 0], [0.25, 0.9995, 0.0, -1.0], atol=1e-12)
    np.testing.assert_allclose(qd[:3, 0], [0.5, 0.5, -2.0], atol=1e-12)
    assert np.all(qdd == 0)
    dq, dqd, _ = jumps(tr, [2.0])
    assert dq < 1e-8 and dqd == pytest.approx(2.5)   # continuous position, velocity jumps


def test_pulse_linear_is_eq3():
    times, pos = np.array([0.0, 2.0, 3.0]), col([0.0, 1.0, -1.0])
    pl = PulseLinear(times, pos, points_per_s=100.0)
    # delta_k = |theta_k - theta_{k-1}| / n_k with n_k = 200 and 100 points
    np.testing.assert_allclose(pl.delta[:, 0], [1.0 / 200, 2.0 / 100])
    t = np.array([0.5, 2.5])
    ql, _, _ = pl.evaluate(t)
    d = pl.delta_at(t)
    behind = PulseLinear.pulse(ql[0], d[0], np.array([0.2]))    # linear point 0.25 ahead of the actual 0.2
    ahead = PulseLinear.pulse(ql[1], d[1], np.array([0.1]))     # linear point 0.0 below the actual 0.1
    assert behind[0] == pytest.approx(0.25 + 0.005)
    assert ahead[0] == pytest.approx(0.0 - 0.02)
    assert PulseLinear.pulse(ql[0], d[0], ql[0])[0] == ql[0][0]          # sgn(0) = 0
    assert PulseLinear.pulse(ql[0], d[0], None)[0] == ql[0][0]           # no actual position: linear


def test_cubic_spline_is_c2_and_clamped():
    times = np.array([0.0, 1.0, 2.5, 4.0])
    pos = col([0.0, 0.4, -0.2, 0.1])
    tr = cubic(times, pos)
    q, qd, _ = tr.evaluate(times)
    np.testing.assert_allclose(q[:, 0], pos[:, 0], atol=1e-12)
    assert abs(qd[0, 0]) < 1e-12 and abs(qd[-1, 0]) < 1e-12
    dq, dqd, dqdd = jumps(tr, times[1:-1])
    assert dq < 1e-8 and dqd < 1e-7 and dqdd < 1e-6


def test_cubic_hermite_with_waypoint_velocities_is_c1():
    times, pos, vel = np.array([0.0, 1.0, 2.0]), col([0.0, 1.0, 0.0]), col([0.0, 0.5, 0.0])
    tr = cubic(times, pos, vel)
    q, qd, _ = tr.evaluate(times)
    np.testing.assert_allclose(qd[:, 0], vel[:, 0], atol=1e-12)
    # by hand: on [0, 1] the Hermite cubic with p0=0, v0=0, p1=1, v1=0.5 is 2.5 t^2 - 1.5 t^3
    assert tr.evaluate(np.array([0.5]))[0][0, 0] == pytest.approx(2.5 * 0.25 - 1.5 * 0.125)


def test_quintic_is_c2_with_rest_at_the_ends():
    times = np.array([0.0, 1.0, 2.0, 3.5])
    pos = col([0.0, 0.5, 0.8, 0.0])
    tr = quintic(times, pos)
    q, qd, qdd = tr.evaluate(times)
    np.testing.assert_allclose(q[:, 0], pos[:, 0], atol=1e-12)
    np.testing.assert_allclose(qd[:, 0], heuristic_velocities(times, pos)[:, 0], atol=1e-12)
    np.testing.assert_allclose(qdd[:, 0], 0.0, atol=1e-9)
    dq, dqd, dqdd = jumps(tr, times[1:-1])
    assert dq < 1e-8 and dqd < 1e-7 and dqdd < 1e-5


def test_heuristic_velocities_by_hand():
    v = heuristic_velocities(np.array([0.0, 1.0, 2.0, 3.0]), col([0.0, 1.0, 3.0, 2.0]))
    np.testing.assert_allclose(v[:, 0], [0.0, 1.5, 0.0, 0.0])   # mean of 1 and 2; reversal -> 0
