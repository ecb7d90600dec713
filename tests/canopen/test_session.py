"""A lockstep zhang2011 session over the emulated bus against the same
session on the simulated plant: tracking within one encoder increment."""
from __future__ import annotations

import numpy as np
import pytest

from rehab_hw_canopen.session import compare_with_simulation, run_canopen_session
from rehab_tools.inprocess import run_inprocess
from rehab_tools.nodeset import load_nodeset

DURATION_S = 2.0


def test_lockstep_session_tracks_like_the_simulated_plant() -> None:
    can = run_canopen_session("zhang2011", DURATION_S)
    sim = run_inprocess(load_nodeset("zhang2011"), DURATION_S)
    assert can.extras["faults"] == []
    cmp = compare_with_simulation(sim, can)
    res = 2 * np.pi / 2**17
    assert cmp.resolution_rad == [res, res]
    assert cmp.within_counts(1.0), "\n".join(cmp.lines())
    # the runs are the same session step by step, not merely alike on average
    assert max(cmp.max_position_difference) <= 1.0 * res + 1e-12, "\n".join(cmp.lines())
    # and the leg really moved along the circle (both runs track, neither sits still)
    assert np.ptp(can.q[:, 0]) > 0.1
    np.testing.assert_allclose(can.tau, sim.tau, atol=1.0)


def test_session_bag_is_analysed_like_a_recorded_one(tmp_path) -> None:
    from rehab_analysis.bag_analysis import analyze_bag
    from rehab_analysis.metrics import joint_indices
    from rehab_hw_canopen.session_bag import write_session_bag

    run = run_canopen_session("zhang2011", 0.5)
    bag = write_session_bag(run, tmp_path / "canopen_session")
    result = analyze_bag(bag, after_s=0.2, require_reference=False)
    direct = joint_indices(run.t, run.q - run.qd, run.tau, 0.2)
    assert result["samples"] == run.t.size
    for j, name in enumerate(run.joint_names):
        for key in ("mae_rad", "rms_rad", "mae_after_rad"):
            assert result["per_joint"][name][key] == pytest.approx(direct[key][j], rel=1e-9)
    # the drives' torque actual is the applied torque, one period behind the command, per mille quantised
    np.testing.assert_allclose(run.extras["effort"][1:], run.tau[:-1], atol=0.064)
