"""The pan2013 reproduction's readings (rehab_studies.repro.pan2013.readings):
what each reading changes in the runs — judged on the runs' results, not on
the overrides it writes —, which runs it can share, and that the control
reading runs exactly the reproduction as it was."""
from __future__ import annotations

import math

import numpy as np
import pytest

from rehab_studies.repro.pan2013 import readings as rd
from rehab_studies.repro.pan2013.config import experiment
from rehab_studies.repro.pan2013.runs import reading_run, run_case, run_job


def test_named_readings_and_checks():
    control = rd.reading("control")
    assert control["sweeps"] == 4 and control["pulse"] == "offset_step" and control["reading"] == "control"
    assert rd.reading("one_sweep")["sweeps"] == 1
    assert rd.reading("control", ["pulse=accumulate_point", "point_rate_hz=100"])["pulse"] == "accumulate_point"
    for bad in (["sweeps=0"], ["pulse=sometimes"], ["disturbance_kind=sneeze"], ["sae_rate_hz=37"],
                ["error_vs=elsewhere"], ["nonsense=1"], ["damping_ratio=-1"]):
        with pytest.raises(ValueError):
            rd.reading("control", bad)
    with pytest.raises(ValueError):
        rd.reading("no_such_reading")


def test_runs_are_shared_where_a_reading_cannot_change_them():
    a = rd.reading("control", ["pulse=accumulate_step", "sae_rate_hz=100", "error_vs=path"])
    b = rd.reading("control")
    assert rd.run_key(a, "lspb") == rd.run_key(b, "lspb")          # LSPB never uses eq. 3
    assert rd.run_key(a, "pulse_linear") != rd.run_key(b, "pulse_linear")
    c = rd.reading("control", ["sae_rate_hz=100"])                  # evaluation only: the same runs
    assert rd.run_key(c, "pulse_linear") == rd.run_key(b, "pulse_linear")
    # 0 and 0.0 are one value: the same run key, so the same cached run
    assert repr(rd.run_key(rd.reading("control", ["damping_ratio=0"]), "lspb")) == \
        repr(rd.run_key(rd.reading("control", ["damping_ratio=0.0"]), "lspb"))


def _session(items: list[str], method: str = "linear", duration_s: float = 2.9, session: str = "small"):
    """An in-process session of a reading (before the first disturbance at 3 s unless longer)."""
    return reading_run(rd.reading("control", items), method, experiment()["sessions"][session], 1, [], duration_s)[1]


def test_plan_disturbance_and_damping_helpers():
    pos, times = rd.plan_for(1)
    assert pos == [-0.45, 0.45] and times == [0.0, 18.1]
    pos, times = rd.plan_for(4)
    assert pos == [-0.45, 0.45, -0.45, 0.45, -0.45] and times == pytest.approx([0, 4.525, 9.05, 13.575, 18.1])
    b = rd.viscous_friction_for(0.7)
    assert rd.damping_ratio_of(b) == pytest.approx(0.7)
    # the node set's own: (1.5 + 0.91) / (2 sqrt(300 x 0.589)) ~ 0.09
    assert rd.damping_ratio_of(0.91) == pytest.approx(2.41 / (2 * math.sqrt(300 * 0.58899)), rel=1e-3)
    with pytest.raises(ValueError):
        rd.viscous_friction_for(0.01)       # below what the PID's K_d gives alone


def test_sweeps_set_the_reference_speed_of_the_run():
    one, four = _session(["sweeps=1"], duration_s=1.0), _session([], duration_s=1.0)
    # linear: constant speed over the range 0.9 rad, in 18.1 s (one sweep) or 18.1 / 4 s
    assert one.qd_dot[500, 0] == pytest.approx(0.9 / 18.1, rel=1e-9)
    assert four.qd_dot[500, 0] == pytest.approx(4 * 0.9 / 18.1, rel=1e-9)


def test_damping_ratio_sets_the_arms_friction_in_the_run():
    """At constant speed v the PID's steady error is b v / K_p: under damping
    ratio 0.7 it grows by the viscous friction's ratio (the plant got b)."""
    base, damped = _session(["sweeps=1"]), _session(["sweeps=1", "damping_ratio=0.7"])
    w = base.t > 1.5
    ratio = float(np.mean((damped.q - damped.qd)[w, 0]) / np.mean((base.q - base.qd)[w, 0]))
    assert ratio == pytest.approx(rd.viscous_friction_for(0.7) / 0.91, rel=0.1)


def test_disturbance_kind_and_size_reach_the_plant():
    run = _session(["disturbance_kind=tremor", "disturbance_size=2"], duration_s=0.01)
    eps = run.extras["disturbance_episodes"]
    assert [e["kind"] for e in eps] == ["tremor"] * 3
    # the node set's tremor is 1 N m: x 2, with the plant's seeded jitter of at most 20 %
    assert all(e["size_nm"] == 2.0 and 1.6 <= e["amplitude_nm"] <= 2.4 for e in eps)
    mixed = _session([], duration_s=0.01).extras["disturbance_episodes"]
    assert [e["kind"] for e in mixed] == ["twitch", "tremor", "push"]


def test_pulse_readings_change_only_the_methods_that_use_eq3():
    held = _session(["sweeps=1", "pulse=offset_point", "point_rate_hz=100"], method="pulse_linear", duration_s=1.0)
    steps = np.diff(held.qd[200:400, 0])
    moving = np.flatnonzero(np.abs(steps) > 1e-12)
    assert len(moving) == 19 and np.all(np.diff(moving) == 10)      # a new point every 10 ms, held between
    every_step = _session(["sweeps=1"], method="pulse_linear", duration_s=1.0)
    assert np.count_nonzero(np.abs(np.diff(every_step.qd[200:400, 0])) > 1e-12) > 150
    # linear ignores eq. 3's reading: the same run to the bit
    a = _session(["sweeps=1", "pulse=accumulate_step"], duration_s=1.0)
    b = _session(["sweeps=1"], duration_s=1.0)
    assert a.q.tobytes() == b.q.tobytes() and a.tau.tobytes() == b.tau.tobytes()
    assert rd.error_keys(rd.reading("control", ["sae_rate_hz=100", "error_vs=path"])) == ("mae_path", "sae_path_100hz")


def test_pulse_sign_against_the_impedance_shaped_reference():
    """Under a large push the impedance yields; eq. 3's sign taken against
    θ_l + Δq then differs from the one against θ_l on some steps, and the
    reference differs accordingly — linear's run is untouched."""
    items = ["sweeps=1"]
    bare = _session(items, method="pulse_linear", duration_s=4.5, session="large")
    shaped = _session([*items, "pulse_sign_vs=impedance"], method="pulse_linear", duration_s=4.5, session="large")
    assert bare.qd[:3000].tobytes() == shaped.qd[:3000].tobytes() or \
        np.max(np.abs(bare.qd[:3000] - shaped.qd[:3000])) <= 2 * 0.9 / 18100 + 1e-12
    assert np.max(np.abs(bare.qd - shaped.qd)) > 0          # during the twitch (3-4 s) the signs differ
    lin = _session([*items, "pulse_sign_vs=impedance"], method="linear", duration_s=1.0)
    ref = _session(items, method="linear", duration_s=1.0)
    assert lin.q.tobytes() == ref.q.tobytes()


def test_control_reading_runs_the_reproduction_as_it_was():
    cfg = experiment()
    old = run_case(("pulse_linear", "large", cfg["sessions"]["large"], 1, [], cfg["tail_s"], False))
    r = rd.reading("control")
    new = run_job(("pulse_linear", "large", tuple(cfg["sessions"]["large"]), 1, (), cfg["tail_s"],
                      rd.run_key(r, "pulse_linear")))
    for seg in ("disturbed", "undisturbed"):
        for k in ("mae", "sae", "samples"):
            assert new["summary"][seg][k] == old["summary"][seg][k]
        # against the linear path the pulse linear error differs by at most one δ_k
        assert abs(new["summary"][seg]["mae_path"] - new["summary"][seg]["mae"]) <= 0.9 / 4525 + 1e-12
        # SAE at 100 Hz sums every 10th sample
        assert new["summary"][seg]["sae_100hz"] == pytest.approx(new["summary"][seg]["sae"] / 10, rel=0.05)
    assert new["summary"]["torque"] == old["summary"]["torque"]
    assert np.isfinite(new["summary"]["disturbed"]["sae_path_100hz"])
