"""The streaming accumulators give, in any chunking, what the batch front
(rehab_analysis.metrics, one chunk) and a brute-force loop give; restarts;
bounded thinning; step functions; the synthetic bench bag."""
from __future__ import annotations

import numpy as np
import pytest

from rehab_analysis import metrics
from rehab_analysis.step_function import StepFunction
from rehab_analysis.streaming import Decimator, RateMax, RunningStats, WindowRateMax


def _chunks(n: int, rng) -> list[slice]:
    cuts = np.sort(rng.choice(np.arange(1, n), size=rng.integers(1, 40), replace=False))
    edges = [0, *cuts.tolist(), n]
    return [slice(a, b) for a, b in zip(edges[:-1], edges[1:], strict=False)]


def _fed_in_chunks(seed: int, longest: int):
    """A random signal (t, x) and the accumulators fed it in random chunks."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(50, longest))
    t = np.cumsum(rng.uniform(0.0005, 0.003, n))
    x = rng.normal(0, 3, n)
    stats, rate, win = RunningStats(), RateMax(), WindowRateMax(0.1)
    for s in _chunks(n, rng):
        stats.add(x[s])
        rate.add(t[s], x[s])
        win.add(t[s], x[s])
    return t, x, stats, rate, win


@pytest.mark.parametrize("seed", range(5))
def test_accumulators_equal_the_batch_indices(seed):
    t, x, stats, rate, win = _fed_in_chunks(seed, 3000)
    assert stats.peak == metrics.mae(x)[0] == metrics.mat(x)[0]
    assert stats.sum_abs == pytest.approx(metrics.sae(x)[0], rel=1e-12)
    assert stats.rms == pytest.approx(metrics.rms(x)[0], rel=1e-12)
    assert rate.result == pytest.approx(metrics.mart(t, x)[0], rel=1e-12)
    if t[-1] - t[0] >= 0.1:
        assert win.result == pytest.approx(metrics.mart_window(t, x, 0.1)[0], rel=1e-12)


def _brute(t, x, w=0.1):
    """MART and windowed MART by explicit loops (no shared code with the accumulators)."""
    rate = max(abs((x[i + 1] - x[i]) / (t[i + 1] - t[i])) for i in range(len(t) - 1))
    win = -1.0
    for i in range(len(t)):
        later = [j for j in range(i, len(t)) if t[j] >= t[i] + w - 1e-9]
        if later:
            win = max(win, abs(x[later[0]] - x[i]) / w)
    return rate, (win if win >= 0 else None)


@pytest.mark.parametrize("seed", range(3))
def test_accumulators_equal_a_brute_force_loop(seed):
    t, x, stats, rate, win = _fed_in_chunks(100 + seed, 400)
    brute_rate, brute_win = _brute(t, x)
    assert stats.peak == max(abs(v) for v in x)
    assert stats.sum_abs == pytest.approx(sum(abs(v) for v in x), rel=1e-12)
    assert rate.result == pytest.approx(brute_rate, rel=1e-12)
    assert win.result == (None if brute_win is None else pytest.approx(brute_win, rel=1e-12))


def test_restart_breaks_rates_and_windows():
    t = np.arange(400) * 1e-3
    x = np.where(t >= 0.2, 5.0, 0.0)
    rate, win = RateMax(), WindowRateMax(0.1)
    for part in (slice(0, 200), slice(200, 400)):  # the step falls on the break
        rate.add(t[part], x[part])
        win.add(t[part], x[part])
        rate.restart()
        win.restart()
    assert rate.result == 0.0 and win.result == 0.0
    rate.add(np.array([1.0, 1.001]), np.array([0.0, 1.0]))
    assert rate.result == pytest.approx(1000.0)


def test_nan_samples_are_skipped_and_empty_is_none():
    s, r, w = RunningStats(), RateMax(), WindowRateMax()
    s.add(np.array([np.nan, np.nan]))
    r.add(np.array([0.0, 1.0]), np.array([np.nan, 2.0]))
    assert s.peak is None and s.rms is None and r.result is None and w.result is None
    r.add(np.array([2.0]), np.array([6.0]))
    assert r.result == 4.0


def test_decimator_is_bounded_and_even():
    d = Decimator(capacity=100)
    for start in range(0, 10_000, 333):
        idx = np.arange(start, min(start + 333, 10_000))
        d.add(idx.astype(float))
    (kept,) = d.columns()
    assert len(kept) <= 100 and d.stride == 128
    assert np.all(np.diff(kept) == d.stride) and kept[0] == 0


def test_step_function():
    f = StepFunction(default=-1)
    f.add(np.array([10, 20, 30]), np.array([1, 1, 2]))
    f.add(np.array([25]), np.array([3]))  # out of order
    np.testing.assert_array_equal(f.at(np.array([0, 10, 22, 26, 31])), [-1, 1, 1, 3, 2])
    assert f.changes() == [(10, 1), (25, 3), (30, 2)]
    f.prune(27)
    np.testing.assert_array_equal(f.at(np.array([27, 40])), [3, 2])


def test_synthetic_bench_bag_decodes_like_rosbags(tmp_path):
    from rosbags.highlevel import AnyReader

    from rehab_analysis.bag_analysis import analyze_bag
    from rehab_bag.typestore import rehab_typestore
    from rehab_tools.bench.synthetic import write_synthetic_session

    bag = tmp_path / "syn"
    counts = write_synthetic_session(bag, 2.0)
    assert counts["/joint_states"] == 2001 and counts["/clock"] == 201 and counts["/rehab/safety"] == 21
    with AnyReader([bag], default_typestore=rehab_typestore()) as r:
        conns = [c for c in r.connections if c.topic == "/rehab/reference"]
        refs = [r.deserialize(raw, c.msgtype) for c, _, raw in r.messages(connections=conns)]
    assert [m.step for m in refs] == list(range(2001)) and refs[5].name == ["hip_flexion", "knee_flexion"]
    res = analyze_bag(bag, after_s=1.0)
    assert res["samples"] == 2001 and res["missing"] == []
    assert 0.001 < res["per_joint"]["hip_flexion"]["mae_rad"] < 0.01
