"""A plan is bounded before anything is allocated: its duration (repetitions
included) against max_plan_duration_s, its via points against the robot's
range; and its check samples it chunk by chunk, with the same verdicts as
one pass over the whole plan."""
from __future__ import annotations

import numpy as np
import pytest

import rehab_control.core.interpolation.plan as plan_module
from rehab_control.core.interpolation.plan import PlanError, PlanParameters, make_plan
from rehab_control.core.interpolation.plan_stream import PlanSettings, PlanStream
from rehab_control.core.reference_guard import ReferenceGuard

J = ["j"]
DT = 1e-3


def guard(vmax: float = 3.0) -> ReferenceGuard:
    return ReferenceGuard(np.array([-2.0]), np.array([2.0]), np.array([vmax * DT]))


def test_a_waypoint_at_two_billion_seconds_is_refused_at_once():
    with pytest.raises(PlanError, match="longer than the 1800 s"):
        make_plan(J, J, [[0.0], [0.5]], [0.0, 2e9], max_duration_s=PlanSettings().max_plan_duration_s)


def test_repetitions_count_in_the_duration_before_they_are_expanded():
    with pytest.raises(PlanError, match="longer than"):
        make_plan(J, J, [[0.0], [0.5], [0.0]], [0.0, 1.0, 2.0], repetitions=10**9, max_duration_s=1800.0)
    assert make_plan(J, J, [[0.0], [0.5], [0.0]], [0.0, 1.0, 2.0], repetitions=900,
                     max_duration_s=1800.0).duration_s == 1800.0


def test_the_stream_refuses_a_plan_longer_than_its_settings_allow():
    p = make_plan(J, J, [[0.0], [0.5]], [0.0, 20.0])
    with pytest.raises(PlanError, match="longer than the 10 s"):
        PlanStream(p, guard(), DT, PlanSettings(max_plan_duration_s=10.0))
    assert PlanStream(p, guard(), DT, PlanSettings(max_plan_duration_s=20.0)).plan is p


def test_via_points_outside_the_range_are_refused_before_any_trajectory():
    p = make_plan(J, J, [[0.0], [5.0]], [0.0, 20.0])
    with pytest.raises(PlanError, match="unreachable"):
        PlanStream(p, guard(), DT, PlanSettings())


def test_the_parameter_plan_is_bounded_too():
    pp = PlanParameters(plan_positions=(0.0, 0.5), plan_times_s=(0.0, 4000.0))
    with pytest.raises(PlanError, match="longer than"):
        pp.make(J, 1800.0)
    assert PlanParameters().make(J) is None


@pytest.mark.parametrize("method, positions, times, vmax, expect", [
    ("lspb", [[0.0], [0.5], [0.0]], [0.0, 1.0, 2.0], 3.0, "accepted"),
    ("cubic", [[0.0], [1.99], [1.99], [0.0]], [0.0, 0.3, 0.6, 0.9], 100.0, "outside"),   # overshoots the range
    ("linear", [[0.0], [0.5], [0.0]], [0.0, 0.1, 0.2], 3.0, "eq. 11"),                 # steps too far
    ("pulse_linear", [[0.0], [0.5], [0.0]], [0.0, 1.0, 2.0], 3.0, "accepted"),
    ("pulse_linear", [[0.0], [0.5], [0.0]], [0.0, 0.2, 0.4], 3.0, "eq. 11"),
    ("dynamic", [[0.0], [0.5], [0.0]], [0.0, 1.0, 2.0], 3.0, "accepted"),
])
def test_the_chunked_check_gives_the_verdict_of_one_pass(monkeypatch, method, positions, times, vmax, expect):
    def verdict():
        try:
            PlanStream(make_plan(J, J, positions, times, method=method), guard(vmax), DT, PlanSettings())
        except PlanError as exc:
            return str(exc)
        return "accepted"

    monkeypatch.setattr(plan_module, "CHECK_CHUNK", 10**9)
    whole = verdict()
    for chunk in (3, 256):
        monkeypatch.setattr(plan_module, "CHECK_CHUNK", chunk)
        assert verdict() == whole, chunk
    assert expect in whole
