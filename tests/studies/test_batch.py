"""Batches on Dask (rehab_studies.batch): the same bits serially and on an
embedded cluster, the content cache (a map that adds a column runs only that
column, counted), ties rerun with more seeds, the seeds axis, progress and
its JSON lines, a three-parameter map as small multiples."""
from __future__ import annotations

import argparse
import importlib.util
import io
import json

import fake_study
import numpy as np
import pytest

from rehab_studies import claim_map as cm
from rehab_studies.batch import Batches, BatchOptions
from rehab_studies.progress import Progress


def same_bits(a, b) -> bool:
    """Equal structure, and every float and array equal to the bit."""
    if isinstance(a, dict):
        return isinstance(b, dict) and list(a) == list(b) and all(same_bits(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return type(a) is type(b) and len(a) == len(b) and all(same_bits(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, np.ndarray):
        return isinstance(b, np.ndarray) and a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
    if isinstance(a, float):
        return isinstance(b, float) and a.hex() == b.hex()
    return type(a) is type(b) and a == b


def _runs(counter) -> list[str]:
    return counter.read_text().splitlines() if counter.exists() else []


def _args(tmp_path, axes, **kw) -> argparse.Namespace:
    base = {"map": axes, "seeds": None, "set": [], "json": False, "workers": 0, "scheduler": None,
            "no_cache": False, "cache_dir": str(tmp_path / "cache"), "map_out": str(tmp_path / "maps"),
            "tie_seeds": fake_study.MAP_TIE_SEEDS}
    base.update(kw)
    return argparse.Namespace(**base)


def test_serial_and_distributed_runs_give_the_same_bits():
    """Real runs — a pehlivan2013 run with a seeded tremor and a pan2013
    dynamic session with its arrays — in this process and on a two-worker
    embedded cluster: the same results to the bit."""
    from rehab_studies.repro import pehlivan2013
    from rehab_studies.repro.pan2013 import maps as pan_maps
    from rehab_studies.repro.pan2013.runs import run_job

    cell = {**pehlivan2013.MAP_DEFAULTS, "tremor_nm": 0.01}
    wrist = pehlivan2013.map_jobs(cell, [1, 2], [])[:2]
    pan = [(*j, True) for j in pan_maps.map_jobs(pan_maps.map_base(argparse.Namespace()), [1], [])
           if j[0] == "dynamic" and j[1] == "large"]
    with Batches(BatchOptions(workers=0)) as serial:
        a = serial.map(pehlivan2013.map_run_job, wrist, "serial wrist") + serial.map(run_job, pan, "serial pan")
    with Batches(BatchOptions(workers=2)) as cluster:
        b = cluster.map(pehlivan2013.map_run_job, wrist, "dask wrist") + cluster.map(run_job, pan, "dask pan")
        assert cluster.history[0].where.startswith("embedded Dask LocalCluster, 2 worker")
    assert a[0]["mae_deg"] != a[1]["mae_deg"]                   # the seeds differ, so the test can fail
    assert same_bits(a, b)
    assert not same_bits(a[0], a[1])
    b[2]["arrays"]["tau"][100, 0] = np.nextafter(b[2]["arrays"]["tau"][100, 0], np.inf)
    assert not same_bits(a, b)                                   # one ulp in one sample is seen


def test_a_map_that_adds_a_column_reruns_only_that_column(tmp_path, monkeypatch):
    counter = tmp_path / "runs.txt"
    monkeypatch.setenv("FAKE_STUDY_COUNTER", str(counter))
    assert cm.run_map(fake_study, _args(tmp_path, ["x=1,3"], tie_seeds=0)) == 0
    first = _runs(counter)
    assert len(first) == 2 * 2 + 1                  # two cells x two seeds of a, and b once (shared)
    # one more column, on the cluster this time: only its two runs of a
    assert cm.run_map(fake_study, _args(tmp_path, ["x=1,3,5"], tie_seeds=0, workers=2)) == 0
    added = _runs(counter)[len(first):]
    assert len(added) == 2 and all("5.0" in line for line in added)
    table = json.loads(next((tmp_path / "maps").glob("fake_x*.json")).read_text())
    assert [c["claims"]["a below b"]["holds"] for c in table["cells"]] == [True, False, False]
    assert [b["cached"] for b in table["batches"]] == [5]
    # without the cache every run runs again
    assert cm.run_map(fake_study, _args(tmp_path, ["x=1,3,5"], tie_seeds=0, no_cache=True)) == 0
    assert len(_runs(counter)) == len(first) + 2 + 3 * 2 + 1


def test_a_tie_is_rerun_with_more_seeds_and_the_verdict_says_how_many(tmp_path, monkeypatch):
    counter = tmp_path / "runs.txt"
    monkeypatch.setenv("FAKE_STUDY_COUNTER", str(counter))
    assert cm.run_map(fake_study, _args(tmp_path, ["x=1.0,1.6,2.4,3.0"])) == 0
    table = json.loads(next((tmp_path / "maps").glob("fake_x*.json")).read_text())
    got = [(c["claims"]["a below b"]["holds"], c["claims"]["a below b"]["seeds"]) for c in table["cells"]]
    assert got == [(True, 2), (True, 5), (False, 5), (False, 2)]
    # 4 cells x 2 seeds + b, then the two tied cells' seeds 3..5 only
    assert len(_runs(counter)) == 4 * 2 + 1 + 2 * 3


def test_seeds_are_a_map_axis(tmp_path, monkeypatch):
    monkeypatch.setenv("FAKE_STUDY_COUNTER", "")
    assert cm.run_map(fake_study, _args(tmp_path, ["x=1.6", "seeds=2,5"])) == 0
    table = json.loads(next((tmp_path / "maps").glob("fake_x_x_seeds*.json")).read_text())
    got = [(c["params"]["seeds"], c["claims"]["a below b"]["holds"], len(c["seeds"])) for c in table["cells"]]
    assert got == [(2, "tie", 2), (5, True, 5)]      # a seeds axis is not escalated: it is the question
    with pytest.raises(cm.MapError):
        cm.parse_axes(["seeds=0,2"])


def test_progress_json_line_per_cell_and_the_dashboard(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("FAKE_STUDY_COUNTER", "")
    assert cm.run_map(fake_study, _args(tmp_path, ["x=1,3"], json=True, workers=1, tie_seeds=0,
                                        no_cache=True)) == 0
    out, err = capsys.readouterr()
    json.loads(out)                                        # stdout: the one table
    lines = [json.loads(line) for line in err.splitlines() if line.startswith("{")]
    cells = [r for r in lines if r.get("unit") == "cells"]
    assert [r["done"] for r in cells] == [1, 2] and all(r["total"] == 2 for r in cells)
    assert sorted(r["cell"]["x"] for r in cells) == [1, 3]
    assert {r["claims"]["a below b"] for r in cells} == {True, False}
    assert "2/2 cells" in err and "elapsed" in err
    no_bokeh = importlib.util.find_spec("bokeh") is None
    assert "dashboard:" in err and ("unavailable (bokeh is not installed)" in err) == no_bokeh


def test_progress_bar_counts_and_estimates():
    s = io.StringIO()
    p = Progress("demo", 4, "cells", stream=s, json_lines=True)
    p.start()
    assert "0/4 cells" in s.getvalue() and "estimate after the first" in s.getvalue()
    p.advance(1, {"cell": {"x": 1}})
    record = json.loads([line for line in s.getvalue().splitlines() if line.startswith("{")][0])
    assert record["done"] == 1 and record["total"] == 4 and record["cell"] == {"x": 1}
    assert "1/4 cells" in s.getvalue() and "left" in p.line()


def test_three_parameter_map_is_drawn_as_small_multiples(tmp_path, monkeypatch):
    monkeypatch.setenv("FAKE_STUDY_COUNTER", "")
    args = _args(tmp_path, ["x=1,3", "y=p,q", "seeds=2,5"])
    assert cm.run_map(fake_study, args) == 0
    table = json.loads(next((tmp_path / "maps").glob("fake_x_x_y_x_seeds*.json")).read_text())
    assert len(table["cells"]) == 8 and table["axis_names"] == ["x", "y", "seeds"]
    text = cm.format_table(table)
    assert "seeds = 2" in text and "seeds = 5" in text
    png = next((tmp_path / "maps").glob("fake_x_x_y_x_seeds*.png"))
    from PIL import Image

    w, h = Image.open(png).size
    assert w > h                          # one claim: a row of two panels, one per seeds value
