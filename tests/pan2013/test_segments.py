"""Per-segment indices (rehab_analysis.segments) on hand-built arrays, and the
reproduction's aggregation and claim logic (ties within the seeds' spread)."""
from __future__ import annotations

import numpy as np
import pytest

from rehab_analysis import segments as sg
from rehab_studies.repro.pan2013 import claims as study

T = np.arange(0, 2001) * 1e-3
EPISODES = [{"kind": "twitch", "start_s": 0.5, "duration_s": 0.2}, {"kind": "push", "start_s": 1.5, "duration_s": 0.1}]


def test_disturbed_mask_covers_episodes_and_tails():
    m = sg.disturbed_mask(T, EPISODES, tail_s=0.1)
    assert not m[499] and m[500] and m[799] and not m[800]
    assert m[1500] and m[1699] and not m[1700]
    assert m.sum() == 300 + 200


def test_tracking_and_torque_within_a_mask():
    e = np.zeros(T.size)
    e[600] = -0.02        # disturbed
    e[100] = 0.005        # undisturbed
    tau = np.zeros(T.size)
    tau[550:] = 1.0       # a step inside the disturbed segment
    tau[1000:1200] += 2.0  # a pulse in the undisturbed part
    m = sg.disturbed_mask(T, EPISODES, 0.1)
    d, u = sg.tracking(e, m), sg.tracking(e, ~m)
    assert d["mae_rad"] == [0.02] and d["sae_rad"] == [pytest.approx(0.02)] and d["samples"] == 500
    assert u["mae_rad"] == [0.005] and u["samples"] == 1501
    td, tu = sg.torque(T, tau, m), sg.torque(T, tau, ~m)
    assert td["mat_nm"] == [1.0] and td["mart_nm_s"] == [pytest.approx(1000.0)]
    assert td["mart_0p1s_nm_s"] == [pytest.approx(10.0)]           # 1 N m over 0.1 s inside the segment
    assert tu["mat_nm"] == [3.0] and tu["mart_nm_s"] == [pytest.approx(2000.0)]
    whole = sg.torque(T, tau)
    assert whole["mart_0p1s_nm_s"] == [pytest.approx(20.0)]


def test_runs_of_a_mask():
    assert sg.runs(np.array([True, True, False, True, False, False, True])) == [slice(0, 2), slice(3, 4),
                                                                               slice(6, 7)]
    assert sg.runs(np.zeros(3, dtype=bool)) == [] and sg.runs(np.ones(2, dtype=bool)) == [slice(0, 2)]


def test_no_rate_or_window_pairs_two_runs_of_a_segment():
    """Two disturbed runs 50 ms apart: the torque step in the gap between them is not the segment's."""
    episodes = [{"kind": "a", "start_s": 0.2, "duration_s": 0.2}, {"kind": "b", "start_s": 0.45, "duration_s": 0.2}]
    m = sg.disturbed_mask(T, episodes, tail_s=0.0)
    assert len(sg.runs(m)) == 2
    tau = np.where(T >= 0.42, 3.0, 0.0)  # steps inside the gap [0.4, 0.45)
    d = sg.torque(T, tau, m)
    assert d["mat_nm"] == [3.0] and d["mart_nm_s"] == [0.0] and d["mart_0p1s_nm_s"] == [0.0]
    assert sg.torque(T, tau)["mart_0p1s_nm_s"] == [pytest.approx(30.0)]


def test_method_share():
    method = np.array([0] * 6 + [2] * 3 + [1])
    assert sg.method_share(method) == {"lspb": 0.6, "pulse_linear": 0.3, "linear": 0.1}
    mask = np.array([False] * 6 + [True] * 4)
    assert sg.method_share(method, mask) == {"pulse_linear": 0.75, "linear": 0.25}


def test_session_segments_has_every_index():
    out = sg.session_segments(T, np.zeros(T.size), np.zeros(T.size), np.zeros(T.size, dtype=int), EPISODES, 0.1)
    for seg in ("whole", "disturbed", "undisturbed"):
        assert {"mae_rad", "sae_rad", "mat_nm", "mart_nm_s", "mart_0p1s_nm_s", "method_share"} <= set(out[seg])


def test_compare_and_ties():
    assert study.compare([1.0, 1.1, 0.9], [2.0, 2.1, 1.9]) is True           # a clearly smaller
    assert study.compare([2.0, 2.1, 1.9], [1.0, 1.1, 0.9]) is False
    assert study.compare([1.0, 1.2, 0.8], [1.05, 1.25, 0.85]) == "tie"        # within the spread
    assert study.compare([3.0], [1.0], smaller_is_better=False) is True      # one seed: no spread
    assert study.all_of([True, "tie", True]) == "tie" and study.all_of([True, False, "tie"]) is False
    assert study.all_of([True, True]) is True


def _session(mae_d, sae_d, mae_u, sae_u, mat, mart, mart01, methods_d=None, methods_u=None):
    return {"disturbed": {"mae": mae_d, "sae": sae_d, "samples": 10, "methods": methods_d or {0: 10}},
            "undisturbed": {"mae": mae_u, "sae": sae_u, "samples": 10, "methods": methods_u or {0: 10}},
            "torque": {"mat": mat, "mart": mart, "mart01": mart01}}


def test_combine_makes_the_exclusive_columns_from_both_sessions():
    small = _session(0.01, 0.5, 0.002, 1.0, 3.0, 100.0, 10.0, methods_d={1: 8, 0: 2})
    large = _session(0.02, 0.9, 0.003, 1.5, 5.0, 90.0, 20.0, methods_d={2: 5, 1: 5})
    c = study.combine(small, large)
    assert c["table2"]["undisturbed"] == {"mae": 0.003, "sae": 2.5}
    assert c["table2"]["small"] == {"mae": 0.01, "sae": 0.5} and c["table2"]["large"]["mae"] == 0.02
    assert c["table3"] == {"mat": 5.0, "mart": 100.0, "mart01": 20.0}
    assert c["share"]["small"]["linear"] == 0.8 and c["share"]["large"]["pulse_linear"] == 0.5
    assert c["share"]["undisturbed"]["lspb"] == 1.0


def test_claims_are_evaluated_from_the_seeds():
    def seeds(mae_scale, mart, pl_large):
        return [study.combine(_session(0.01 * mae_scale * f, 0.5 * mae_scale * f, 0.002 * mae_scale,
                                       1.0 * mae_scale, 3.0, mart * f, 10.0),
                              _session(0.02 * mae_scale * f, 0.9 * mae_scale * f, 0.003 * mae_scale,
                                       1.5 * mae_scale, 5.0, mart * f, 20.0,
                                       methods_d={2: pl_large, 0: 10 - pl_large}))
                for f in (0.95, 1.0, 1.05)]
    per_seed = {"linear": seeds(1.0, 300, 0), "pulse_linear": seeds(0.5, 900, 0), "lspb": seeds(1.1, 280, 0),
                "dynamic": seeds(0.8, 281, 7)}
    claims, _ = study.evaluate_claims(per_seed)
    assert claims["pulse_linear_tracks_best"] is True
    assert claims["pulse_linear_by_far_worst_mart"] is True
    assert claims["dynamic_beats_lspb_tracking_disturbed"] is True
    assert claims["dynamic_beats_lspb_mart"] == "tie"               # 281 vs 280 within a 5 % spread
    assert claims["dynamic_beats_lspb_mat"] == "tie"                # equal
    assert claims["dynamic_picks_pulse_linear_more_under_large"] is True
