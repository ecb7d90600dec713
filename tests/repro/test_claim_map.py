"""rehab repro STUDY --map (rehab_studies.claim_map): the grid, shared runs,
verdicts and files on a stand-in study; then a real study's map cells, run
on the embedded Dask cluster, checked against individual runs of the same
cases."""
from __future__ import annotations

import argparse
import json
import types

import numpy as np
import pytest

from rehab_studies import claim_map as cm
from rehab_studies.batch import Batches, BatchOptions
from rehab_studies.map_table import summarise

CALLS: list[tuple] = []


def _job_run(job: tuple) -> dict:
    CALLS.append(job)
    kind, x = job
    return {"kind": kind, "value": float(x) if kind == "a" else 2.0}


def _fake_study() -> types.ModuleType:
    """Claim: "a below b" with a = x (axis x), b = 2 (independent of x: shared)."""
    mod = types.ModuleType("fake_study")
    mod.STUDY = "fake"
    mod.MAP_AXES = {"x": "a's value", "y": "a label only"}
    mod.MAP_SEEDS = 1
    mod.map_base = lambda args: {"x": 0.0, "y": "p"}
    mod.map_jobs = lambda cell, seeds, extra: [("a", cell["x"]), ("b", 0)]
    mod.map_run_job = _job_run

    def claims(cell, results, seeds):
        v = {r["kind"]: r["value"] for r in results.values()}
        margin = (v["b"] - v["a"]) / v["b"]
        return {"a below b": {"holds": True if margin > 0 else "tie" if margin == 0 else False,
                              "margin": margin, "band": 0.0, "what": f"{v['a']} vs {v['b']}"}}
    mod.map_claims = claims
    return mod


def test_axes_are_parsed_and_checked():
    assert cm.parse_axes(["x=1,2.5", "y=p,q"]) == [("x", [1, 2.5]), ("y", ["p", "q"])]
    for bad in (["x"], ["x="], ["x=1", "x=2"], ["a=1", "b=2", "c=3", "d=4"], []):
        with pytest.raises(cm.MapError):
            cm.parse_axes(bad)
    mod = _fake_study()
    with pytest.raises(cm.MapError, match="not a parameter"):
        cm.check_axes(mod, [("plant.seed", [1])])          # the stand-in takes no node parameters
    mod.MAP_NODE_PARAMS = True
    cm.check_axes(mod, [("plant.seed", [1])])
    with pytest.raises(cm.MapError):
        cm.check_axes(mod, [("z", [1])])


def test_cells_share_runs_and_each_says_which_claims_hold():
    mod = _fake_study()
    cells = cm.cells_of([("x", [1.0, 2.0, 3.0]), ("y", ["p", "q"])], mod.map_base(None))
    assert len(cells) == 6 and cells[0] == {"x": 1.0, "y": "p"} and cells[1] == {"x": 1.0, "y": "q"}
    CALLS.clear()
    with Batches(BatchOptions(workers=0)) as batches:
        out, runs = cm.run_cells(mod, cells, [[1]] * len(cells), [], batches)
    assert runs == 4 and len(CALLS) == 4                  # 3 distinct a's + the shared b, each run once
    verdicts = [c["claims"]["a below b"]["holds"] for c in out]
    assert verdicts == [True, True, "tie", "tie", False, False]
    assert out[0]["claims"]["a below b"]["margin"] == pytest.approx(0.5)
    table = {"study": "fake", "axis_names": ["x", "y"], "axes": [{"name": "x", "values": [1.0, 2.0, 3.0]},
                                                                 {"name": "y", "values": ["p", "q"]}],
             "cells": out}
    s = summarise(table)["a below b"]
    assert s["verdict"] == "holds only where the map shows" and len(s["holds_in"]) == 2
    assert {"x": 3.0, "y": "q"} in s["fails_in"]


def test_run_map_writes_the_table_and_the_png(tmp_path, capsys):
    mod = _fake_study()
    args = argparse.Namespace(map=["x=1,3", "y=p"], seeds=None, set=[], json=False, workers=0, no_cache=True,
                              map_out=str(tmp_path))
    assert cm.run_map(mod, args) == 0
    table = json.loads((tmp_path / "fake_x_x_y.json").read_text())
    assert (tmp_path / "fake_x_x_y.png").stat().st_size > 1000
    assert [c["claims"]["a below b"]["holds"] for c in table["cells"]] == [True, False]
    assert table["summary"]["a below b"]["verdict"] == "holds only where the map shows"
    text = capsys.readouterr().out
    assert "a below b: holds only where the map shows (1/2 cells)" in text
    bad = argparse.Namespace(**{**vars(args), "map": ["nope=1"]})
    assert cm.run_map(mod, bad) == 2


def test_pehlivan2013_map_cells_match_individual_runs(tmp_path):
    """A 1 x 2 map (start on/off the trajectory) and the same six cases run one
    by one with the in-process runner: the same errors, so the same verdicts."""
    from rehab_studies.repro import pehlivan2013 as study
    from rehab_tools.inprocess import node_parameters, run_inprocess
    from rehab_tools.nodeset import load_nodeset

    args = argparse.Namespace(map=["start=on,off"], seeds=None, set=[], json=True, workers=2, no_cache=True,
                              map_out=str(tmp_path))
    assert cm.run_map(study, args) == 0
    table = json.loads(next(tmp_path.glob("pehlivan2013_*.json")).read_text())
    cp = node_parameters(load_nodeset("pehlivan2013"), "rehab_control", "controller")
    lam, kd = float(cp["sl_lambda"][0]), float(cp["sl_kd"][0])
    for cell in table["cells"]:
        err = {}
        for case, over in study.cases(lam, kd).items():
            start = [] if cell["params"]["start"] == "on" else [f"plant.initial_positions=[{study.OFF_START_RAD}]"]
            run = run_inprocess(load_nodeset("pehlivan2013"), None, [*over, *start])
            w = run.t >= study.SETTLE_S
            err[case] = float(np.degrees(np.abs(run.q[w, 0] - run.qd[w, 0])).max())
        c = cell["claims"]
        better = c["adaptive better than PD with the same gains"]
        assert better["holds"] == (err["adaptive"] < err["pd_same_gains"])
        assert better["margin"] == pytest.approx((err["pd_same_gains"] - err["adaptive"]) / err["pd_same_gains"])
        ratio = max(err["adaptive"], err["pd_3x_gains"]) / min(err["adaptive"], err["pd_3x_gains"])
        within = c[f"PD at 3x gains within {study.FACTOR:g}x of adaptive"]
        assert within["holds"] == (ratio <= study.FACTOR)
        assert within["margin"] == pytest.approx(study.FACTOR / ratio - 1.0)


def test_pan2013_map_cell_matches_the_old_runner(tmp_path):
    """One cell of a pan2013 map under the control reading, one seed, against
    the eight sessions run one by one with the study's original runner
    (run_case) and judged by the study's claim logic."""
    from rehab_studies.repro import pan2013 as study
    from rehab_studies.repro.pan2013.claims import claim_verdicts, combine
    from rehab_studies.repro.pan2013.config import experiment
    from rehab_studies.repro.pan2013.runs import run_case

    args = argparse.Namespace(map=["disturbance_size=1"], seeds=1, set=[], json=True, workers=2, no_cache=True,
                              map_out=str(tmp_path), reading="control", with_=[], tie_seeds=0)
    assert cm.run_map(study, args) == 0
    table = json.loads(next(tmp_path.glob("pan2013_*.json")).read_text())
    cfg = experiment()
    runs = {(m, s): run_case((m, s, cfg["sessions"][s], 1, [], cfg["tail_s"], False))["summary"]
            for m in cfg["methods"] for s in cfg["sessions"]}
    per_seed = {m: [combine(runs[(m, "small")], runs[(m, "large")])] for m in cfg["methods"]}
    expected = claim_verdicts(per_seed)
    got = table["cells"][0]["claims"]
    assert set(got) == set(expected)
    for name, v in expected.items():
        assert got[name]["holds"] == v["holds"], name
        assert got[name]["margin"] == pytest.approx(v["margin"]), name
