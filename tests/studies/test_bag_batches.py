"""Many bags as one Dask batch (rehab_studies.bag_batches): the comparison
of ``rehab compare`` and the per-bag analysis give what the serial code
gives, rows in the bags' order, a bad bag named with its reason."""
from __future__ import annotations

import shutil
from pathlib import Path

from test_batch import same_bits

from rehab_analysis.bag_analysis import analyze_bag
from rehab_analysis.compare import compare_bags
from rehab_studies.bag_batches import analyze_bags, compare_bags_batched
from rehab_studies.batch import Batches, BatchOptions

SAMPLE = Path(__file__).resolve().parents[2] / "bags" / "sample"


def _bags(tmp_path) -> list[Path]:
    a, b = tmp_path / "week1", tmp_path / "week2"
    shutil.copytree(SAMPLE, a)
    shutil.copytree(SAMPLE, b)
    bad = tmp_path / "not_a_bag"
    bad.mkdir()
    (bad / "notes.txt").write_text("no bag here\n")
    return [a, bad, b]


def test_compare_on_the_cluster_equals_the_serial_comparison(tmp_path):
    bags = _bags(tmp_path)
    serial = compare_bags(bags, after_s=2.0, labels=["w1", "bad", "w2"])
    with Batches(BatchOptions(workers=2)) as batches:
        got = compare_bags_batched(bags, 2.0, ["w1", "bad", "w2"], batches)
        assert batches.history[-1].where.startswith("embedded Dask")
    assert got.rows and [r["session"] for r in got.rows] == [r["session"] for r in serial.rows]
    assert same_bits(got.rows, serial.rows)
    assert got.errors == serial.errors and list(got.errors) == [str(bags[1])]
    assert got.warnings == serial.warnings


def test_analyze_many_bags(tmp_path):
    bags = _bags(tmp_path)
    with Batches(BatchOptions(workers=0)) as batches:
        out = analyze_bags(bags, 2.0, batches)
    assert [a.bag for a in out] == [str(b) for b in bags]
    assert out[1].result is None and out[1].error
    assert same_bits(out[0].result, analyze_bag(bags[0], after_s=2.0, require_reference=False))
