"""The pan2013 node set through the real graph (separate processes, lockstep,
recorded) agrees with the in-process runner to round-off, with the dynamic
strategy switching on the PSTIL; and `rehab repro` lists the study."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from rehab_analysis.segment_report import analyze_segments, session_arrays
from rehab_tools.inprocess import run_inprocess
from rehab_tools.nodeset import load_nodeset
from rehab_tools.runner import run_nodeset

DURATION = 1.5
OVERRIDES = ["interpolator.method=dynamic", "plant.disturbances=twitch 0.3 0.6 4.0; tremor 0.9 0.4 2.0",
             "plant.seed=21"]


@pytest.fixture(scope="module")
def graph_bag(tmp_path_factory):
    bag = tmp_path_factory.mktemp("pan2013") / "dyn"
    res = run_nodeset(load_nodeset("pan2013"), duration_s=DURATION, bag=bag, overrides=list(OVERRIDES),
                      log=lambda m: None, wall_timeout_s=180)
    assert res.ok, res.problems
    return bag


def test_graph_and_inprocess_agree_with_the_dynamic_strategy(graph_bag):
    g = session_arrays(graph_bag)
    run = run_inprocess(load_nodeset("pan2013"), DURATION, list(OVERRIDES))
    assert g["q"].shape == run.q.shape == (int(DURATION * 1000) + 1, 1)
    assert np.max(np.abs(g["q"] - run.q)) <= 1e-9
    assert np.max(np.abs(g["qd"] - run.qd)) <= 1e-9
    assert np.max(np.abs(g["tau"] - run.tau)) <= 1e-9
    np.testing.assert_array_equal(g["method"], run.method)
    assert len(set(run.method.tolist())) >= 2            # it did switch
    p = g["pstil"]
    assert p["step"][0] == 1 and np.array_equal(p["level"], run.extras["level"][p["step"]])
    assert np.max(np.abs(p["rho_max"] - run.extras["rho_max"][p["step"]])) <= 1e-12


def test_segments_of_the_recorded_bag(graph_bag):
    r = analyze_segments(graph_bag, tail_s=0.2)
    assert [e["kind"] for e in r["episodes"]] == ["twitch", "tremor"]
    # twitch 0.3 + 0.6 s and tremor 0.9 + 0.4 s, each with 0.2 s of tail: [0.3, 1.5) = 1200 samples of 1501
    assert r["disturbed"]["samples"] == 1200 and r["undisturbed"]["samples"] == 301
    assert r["disturbed"]["mae_rad"][0] > r["undisturbed"]["mae_rad"][0]
    out = subprocess.run([sys.executable, "-m", "rehab_tools.cli", "segments", str(graph_bag), "--tail", "0.2"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and "disturbed" in out.stdout and "twitch" in out.stdout


def test_repro_lists_pan2013_and_checks_overrides():
    out = subprocess.run([sys.executable, "-m", "rehab_tools.cli", "repro", "--help"], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0 and "pan2013" in out.stdout
    bad = subprocess.run([sys.executable, "-m", "rehab_tools.cli", "repro", "pan2013", "--set", "bogus=1",
                          "--no-graph"], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "bogus" in bad.stderr
