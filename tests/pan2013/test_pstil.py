"""PSTIL: the sliding features of eq. 1, the fuzzy surface of Table 1 at its
corners and centre, and the evaluator's step bookkeeping."""
from __future__ import annotations

import math

import numpy as np
import pytest

from rehab_control.core.pstil.evaluator import PstilEvaluator, PstilSettings
from rehab_control.core.pstil.fuzzy import TABLE1, FuzzyPstil, memberships
from rehab_control.core.pstil.pstil_features import SlidingFeatures, sliding_std

# centroid of the half-triangle NZ on [0, 0.25] (continuous: 1/12), on the 201-point grid
GRID = np.linspace(0, 1, 201)


def centroid(mu):
    return float(np.dot(mu, GRID) / mu.sum())


NZ_ALONE = centroid(np.clip(1 - GRID / 0.25, 0, 1))
PB_ALONE = 1.0 - NZ_ALONE


def test_eq1_by_hand():
    # the window 1..10: mean 5.5, sum of squared deviations 82.5, / (n - 1) = 9.1667
    f = SlidingFeatures(1, 10)
    for k in range(1, 11):
        f.push(np.array([float(k)]), np.array([2.0 * k]))
    fp, fv, rng = f.features()
    assert fp[0] == pytest.approx(math.sqrt(82.5 / 9))
    assert fv[0] == pytest.approx(2 * math.sqrt(82.5 / 9))
    assert rng[0] == pytest.approx(9.0)
    f.push(np.array([100.0]), np.array([0.0]))           # slides: 2..10, 100
    w = np.array([2, 3, 4, 5, 6, 7, 8, 9, 10, 100.0])
    assert f.features()[0][0] == pytest.approx(np.sqrt(np.sum((w - w.mean()) ** 2) / 9))


def test_features_are_zero_until_the_window_is_full():
    f = SlidingFeatures(2, 10)
    for k in range(9):
        f.push(np.array([k, -k]), np.array([k, k]))
    assert not f.full and all(np.all(x == 0) for x in f.features())


def test_vectorised_series_matches_the_ring_buffer():
    x = np.random.default_rng(3).normal(size=200)
    f = SlidingFeatures(1, 10)
    series = sliding_std(x, 10)
    for k in range(200):
        if k >= 10:   # the feature of step k is over samples k-10 .. k-1
            assert f.features()[0][0] == pytest.approx(series[k], rel=1e-12)
        f.push(np.array([x[k]]), np.array([0.0]))


def test_memberships_cover_the_domain():
    x = np.linspace(-0.5, 1.5, 101)
    mu = memberships(x, -0.1, 1.0)
    np.testing.assert_allclose(mu.sum(axis=1), 1.0, atol=1e-12)   # triangles with shoulders: a partition
    assert np.all(mu[x <= -0.1, 0] == 1) and np.all(mu[x >= 1.0, 4] == 1)
    # centres at -0.1 + i * 0.275
    for i, c in enumerate(-0.1 + 0.275 * np.arange(5)):
        assert memberships(np.array([c]), -0.1, 1.0)[0, i] == pytest.approx(1.0)


def test_fuzzy_surface_at_the_corners_and_centre_of_table1():
    f = FuzzyPstil()
    lo_p, hi_p, lo_v, hi_v = -0.1, 1.0, -0.2, 1.2
    assert f.rho(lo_p, lo_v) == pytest.approx(NZ_ALONE)              # NZ, NZ -> NZ
    assert f.rho(hi_p, hi_v) == pytest.approx(PB_ALONE)              # PB, PB -> PB
    assert f.rho(hi_p, lo_v) == pytest.approx(0.5)                   # chi_v NZ, chi_p PB -> PS
    assert f.rho(lo_p, hi_v) == pytest.approx(0.5)                   # chi_v PB, chi_p NZ -> PS
    assert f.rho(0.45, 0.5) == pytest.approx(0.5)                    # PS, PS -> PS
    assert NZ_ALONE == pytest.approx(1 / 12, abs=2e-3)
    # outside the domains the inputs are clipped
    assert f.rho(-5.0, -5.0) == f.rho(lo_p, lo_v) and f.rho(9.0, 9.0) == f.rho(hi_p, hi_v)


def test_every_rule_of_table1_alone():
    f = FuzzyPstil()
    centre = {name: 0.25 * i for i, name in enumerate(("NZ", "ZE", "PS", "PM", "PB"))}
    for v in range(5):
        for p in range(5):
            chi_p = -0.1 + 0.275 * p
            chi_v = -0.2 + 0.35 * v
            out = TABLE1[v][p]
            expect = {"NZ": NZ_ALONE, "PB": PB_ALONE}.get(out, centre[out])
            assert f.rho(chi_p, chi_v) == pytest.approx(expect, abs=1e-9), (v, p, out)


def test_surface_rises_across_the_domain():
    # Table 1 is monotone; the Mamdani centroid of clipped sets may dip a little
    # between set centres (a clipped half-triangle's centroid moves inwards):
    # here by at most 0.0135, never by more than 0.02.
    f = FuzzyPstil()
    s = f.surface(np.linspace(-0.1, 1.0, 23), np.linspace(-0.2, 1.2, 23))
    assert np.min(np.diff(s, axis=0)) > -0.02 and np.min(np.diff(s, axis=1)) > -0.02
    diag = np.diag(s)
    assert diag[0] < diag[11] < diag[-1]


def test_evaluator_scales_into_the_domains_and_reports_the_next_step():
    s = PstilSettings(chi_p_scale=100.0, chi_v_scale=10.0, k_p=0.5, k_v=2.0, rho_small=0.3, rho_large=0.6)
    ev = PstilEvaluator(1, s)
    out = None
    for k in range(12):
        out = ev.update(k, np.array([0.001 * (k % 2)]), np.array([0.01 * (k % 3)]))
    assert out.step == 12                                   # errors of step 11 in, PSTIL of step 12 out
    fp, fv, rng = out.position_feature[0], out.velocity_feature[0], out.error_range[0]
    assert out.chi_p[0] == pytest.approx(-0.1 + 100 * (fp + 0.5 * rng))
    assert out.chi_v[0] == pytest.approx(-0.2 + 10 * (fv + 2.0 * rng))
    assert out.rho[0] == pytest.approx(FuzzyPstil().rho(out.chi_p[0], out.chi_v[0]))
    quiet = PstilEvaluator(1, s)
    for k in range(12):
        q = quiet.update(k, np.zeros(1), np.zeros(1))
    assert q.rho_max < out.rho_max and q.level == 0


def test_a_large_error_burst_raises_the_level():
    ev = PstilEvaluator(1, PstilSettings(chi_p_scale=500.0, chi_v_scale=30.0, rho_small=0.25, rho_large=0.45))
    levels = [ev.update(k, np.zeros(1), np.zeros(1)).level for k in range(20)]
    rng = np.random.default_rng(0)
    levels += [ev.update(k, rng.normal(0, 0.003, 1), rng.normal(0, 0.05, 1)).level for k in range(20, 60)]
    assert max(levels[:20]) == 0 and max(levels[30:]) == 2
