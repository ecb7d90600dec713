"""Known-answer tests of the pan2013 / zhang2011 indices (rehab_analysis.metrics)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from rehab_analysis import metrics

E = np.array([[0.1, -0.2], [-0.3, 0.1], [0.2, 0.0]])
T3 = np.array([0.0, 1.0, 2.0])


def test_mae_sae_rms() -> None:
    np.testing.assert_allclose(metrics.mae(E), [0.3, 0.2], rtol=0, atol=1e-15)
    np.testing.assert_allclose(metrics.sae(E), [0.6, 0.3], rtol=1e-15)
    np.testing.assert_allclose(
        metrics.rms(E), [math.sqrt(0.14 / 3), math.sqrt(0.05 / 3)], rtol=1e-15
    )


def test_one_dimensional_input_is_one_joint() -> None:
    out = metrics.mae([0.5, -2.0, 1.0])
    assert out.shape == (1,)
    assert out[0] == 2.0
    assert metrics.sae([0.5, -2.0, 1.0])[0] == 3.5


def test_mae_after() -> None:
    # only t >= 1 s counts (the sample at exactly after_s included)
    np.testing.assert_allclose(metrics.mae_after(T3, E, 1.0), [0.3, 0.1])
    np.testing.assert_allclose(metrics.mae_after(T3, E, 1.5), [0.2, 0.0])


def test_mat() -> None:
    tau = np.array([[1.0, -7.5], [-4.0, 2.0]])
    np.testing.assert_array_equal(metrics.mat(tau), [4.0, 7.5])


def test_mart_consecutive_rate() -> None:
    t = np.array([0.0, 0.001, 0.002, 0.004])
    tau = np.array([[0.0, 0.0], [1.0, -0.5], [0.5, -0.5], [0.5, 3.5]])
    # joint 0: rates 1000, -500, 0 ; joint 1: -500, 0, 2000
    np.testing.assert_allclose(metrics.mart(t, tau), [1000.0, 2000.0], rtol=1e-12)


def test_mart_window_uses_sample_at_or_after() -> None:
    t = np.array([0.0, 0.05, 0.12, 0.3])
    tau = np.array([0.0, 1.0, 4.0, 10.0])
    # i=0 -> t=0.12 (|4-0|/0.1=40), i=1 -> 0.3 (90), i=2 -> 0.3 (60), i=3 none
    np.testing.assert_allclose(metrics.mart_window(t, tau), [90.0], rtol=1e-12)


def test_mart_window_exact_grid_step() -> None:
    # 1 kHz grid built from integer ns: t + 0.1 lands exactly on a sample
    t = np.arange(301) * 1_000_000 * 1e-9
    tau = np.where(np.arange(301) >= 150, 2.0, 0.0)
    np.testing.assert_allclose(metrics.mart_window(t, tau, 0.1), [20.0], rtol=1e-12)
    ramp = np.column_stack([3.0 * t, -t])
    np.testing.assert_allclose(metrics.mart_window(t, ramp), [3.0, 1.0], rtol=1e-9)
    np.testing.assert_allclose(metrics.mart(t, ramp), [3.0, 1.0], rtol=1e-9)


def test_joint_indices() -> None:
    t = np.arange(5) * 0.05
    e = np.array([[0.1, 0.0], [-0.2, 0.0], [0.0, 0.0], [0.05, -0.01], [0.0, 0.02]])
    tau = np.array([[0.0, 1.0], [1.0, 1.0], [1.0, 1.0], [3.0, 1.0], [3.0, -1.0]])
    out = metrics.joint_indices(t, e, tau, after_s=0.1)
    assert list(out) == list(metrics.INDEX_KEYS)
    assert all(isinstance(v, float) for vals in out.values() for v in vals)
    np.testing.assert_allclose(out["mae_rad"], [0.2, 0.02])
    np.testing.assert_allclose(out["sae_rad"], [0.35, 0.03])
    np.testing.assert_allclose(out["rms_rad"], np.sqrt(np.mean(e**2, axis=0)))
    np.testing.assert_allclose(out["mae_after_rad"], [0.05, 0.02])
    np.testing.assert_allclose(out["mat_nm"], [3.0, 1.0])
    np.testing.assert_allclose(out["mart_nm_s"], [40.0, 40.0])
    # window 0.1 s = two samples: joint 0 max |tau[i+2]-tau[i]| = 2 -> 20
    np.testing.assert_allclose(out["mart_0p1s_nm_s"], [20.0, 20.0])


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: metrics.mae(np.empty((0, 2))), "empty"),
        (lambda: metrics.sae([]), "empty"),
        (lambda: metrics.rms([[np.nan, 0.0]]), "NaN"),
        (lambda: metrics.mat([1.0, np.inf]), "NaN"),
        (lambda: metrics.mae_after([0.0, 1.0], [0.1, 0.2], 5.0), "no samples at or after"),
        (lambda: metrics.mae_after([0.0, 1.0, 2.0], [0.1, 0.2], 0.0), "samples"),
        (lambda: metrics.mart([0.0, 0.0], [1.0, 2.0]), "strictly increasing"),
        (lambda: metrics.mart([0.0], [1.0]), "two samples"),
        (lambda: metrics.mart([np.nan, 1.0], [1.0, 2.0]), "NaN"),
        (lambda: metrics.mart_window([0.0, 0.05], [1.0, 2.0]), "shorter than"),
        (lambda: metrics.mart_window([0.0, 0.5], [1.0, 2.0], 0.0), "positive"),
        (lambda: metrics.mae(np.zeros((2, 2, 2))), "shape"),
        (
            lambda: metrics.joint_indices([0.0, 1.0], np.zeros((2, 2)), np.zeros((2, 3)), 0.0),
            "shape",
        ),
    ],
)
def test_errors(call, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        call()
