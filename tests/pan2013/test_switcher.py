"""The dynamic strategy: level hysteresis, the method dwell, the bumpless
switch, and the dynamic plan stream driven by PSTIL levels."""
from __future__ import annotations

import types

import numpy as np
import pytest

from rehab_contracts.codes import METHOD_CODES
from rehab_control.core.interpolation.dynamic_switcher import BumplessOffset, LevelClassifier, MethodSwitcher
from rehab_control.core.interpolation.plan import make_plan
from rehab_control.core.interpolation.plan_stream import PlanSettings, PlanStream
from rehab_control.core.reference_guard import ReferenceGuard

DT = 0.001


def test_level_rises_at_the_threshold_and_falls_below_it_minus_the_hysteresis():
    c = LevelClassifier(0.3, 0.6, 0.05)
    seq = [0.1, 0.3, 0.27, 0.26, 0.24, 0.6, 0.56, 0.54, 0.3, 0.2]
    assert [c.update(r) for r in seq] == [0, 1, 1, 1, 0, 2, 2, 1, 1, 0]


def test_without_hysteresis_the_level_chatters_with_it_not():
    rho = 0.3 + 0.01 * np.sin(np.arange(200))          # hovering around the threshold
    plain = LevelClassifier(0.3, 0.6, 0.0).classify(rho)
    held = LevelClassifier(0.3, 0.6, 0.02).classify(rho)
    assert np.count_nonzero(np.diff(plain)) > 50
    assert np.count_nonzero(np.diff(held)) <= 1


def test_vectorised_levels_equal_the_sequential_ones():
    rho = np.abs(np.random.default_rng(1).normal(0.35, 0.2, 2000))
    seq = LevelClassifier(0.3, 0.55, 0.03)
    expected = [seq.update(r) for r in rho]
    np.testing.assert_array_equal(LevelClassifier(0.3, 0.55, 0.03).classify(rho), expected)


def test_switcher_rises_at_once_and_falls_after_the_dwell():
    s = MethodSwitcher(dwell_s=0.5)
    t = np.arange(0, 2.0, DT)
    levels = np.where((t >= 0.2) & (t < 0.25), 2, np.where((t >= 0.25) & (t < 0.3), 1, 0))
    methods = [s.update(tk, lv) for tk, lv in zip(t, levels, strict=False)]
    first_pl = methods.index("pulse_linear")
    assert t[first_pl] == pytest.approx(0.2)                  # no delay on the way up
    last_pl = len(methods) - 1 - methods[::-1].index("pulse_linear")
    # held while the last large level (t = 0.249) is less than the dwell ago
    assert t[last_pl] == pytest.approx(0.249 + 0.5 - DT)
    assert methods[last_pl + 1] == "linear"                   # then the small level seen within the dwell
    assert methods[-1] == "lspb"
    changes = sum(1 for a, b in zip(methods, methods[1:], strict=False) if a != b)
    assert changes == 3


def test_vectorised_dwell_equals_the_sequential_switcher():
    levels = np.random.default_rng(2).integers(0, 3, 3000) * (np.random.default_rng(3).random(3000) < 0.02)
    s = MethodSwitcher(dwell_s=0.05)
    seq = [("lspb", "linear", "pulse_linear").index(s.update(k * DT, lv)) for k, lv in enumerate(levels)]
    np.testing.assert_array_equal(MethodSwitcher(dwell_s=0.05).level_sequence(levels, DT), seq)


def test_bumpless_offset_starts_at_the_difference_and_ends_at_rest():
    b = BumplessOffset(1, 0.5)
    b.start(1.0, np.array([0.02]), np.array([-0.1]), np.array([0.3]))
    d, dd, ddd = b.value(1.0)
    assert (d[0], dd[0], ddd[0]) == pytest.approx((0.02, -0.1, 0.3))
    assert all(abs(x[0]) < 1e-8 for x in b.value(1.5 - 1e-9))
    assert not b.value(1.6)[0].any() and not b.active


def _dynamic_stream(**kw):
    p = make_plan(["j"], ["j"], [[-0.45], [0.45], [-0.45]], [0.0, 4.0, 8.0], method="dynamic", blend_time_s=0.5)
    g = ReferenceGuard(np.array([-2.7]), np.array([2.7]), np.array([3.0 * DT]))
    return PlanStream(p, g, DT, PlanSettings(**kw))


def run_levels(stream, levels, q_actual_offset=-0.002):
    out = []
    for k, lv in enumerate(levels):
        qa = None
        if out:
            qa = out[-1].q + q_actual_offset
        pstil = types.SimpleNamespace(level=int(lv)) if k >= 2 else None
        out.append(stream.sample(k, qa, pstil))
    return out


def test_dynamic_stream_follows_the_levels_with_the_dwell():
    levels = np.zeros(6000, dtype=int)
    levels[1000:1500] = 1
    levels[3000:3300] = 2
    out = run_levels(_dynamic_stream(dwell_s=0.5), levels)
    m = np.array([r.method for r in out])
    assert m[999] == METHOD_CODES["lspb"] and m[1000] == METHOD_CODES["linear"]
    assert m[1998] == METHOD_CODES["linear"] and m[1999] == METHOD_CODES["lspb"]   # 0.5 s after step 1499
    assert m[3000] == METHOD_CODES["pulse_linear"] and m[3800] == METHOD_CODES["lspb"]


def test_a_method_switch_adds_no_step_to_the_reference():
    levels = np.zeros(4000, dtype=int)
    levels[300:700] = 2          # the first segment, where LSPB and linear paths differ the most
    smooth = run_levels(_dynamic_stream(dwell_s=0.2, method_switch_s=0.5), levels)
    hard = run_levels(_dynamic_stream(dwell_s=0.2, method_switch_s=0.0), levels)
    lspb_only = run_levels(_dynamic_stream(), np.zeros(4000, dtype=int))
    step = lambda rs: np.max(np.abs(np.diff([r.q[0] for r in rs])))  # noqa: E731
    # with the bumpless switch the largest step per period stays near the plan's own
    # (~0.2 mrad at 0.2 rad/s plus pulse linear's 2 delta); a hard switch jumps by the path difference
    assert step(smooth) < 2.5 * step(lspb_only) + 1e-4
    assert step(hard) > 5 * step(smooth)
