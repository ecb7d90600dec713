"""zhang2011 foot circle: geometry, derivatives, period."""
from __future__ import annotations

import numpy as np
import pytest

from rehab_contracts.zhang2011_model import forward_kinematics
from rehab_control.core.circle_trajectory import FootCircle

TIMES = np.linspace(0.0, 8.0, 97)


def test_foot_is_on_the_circle() -> None:
    c = FootCircle()
    for t in TIMES:
        q, _, _ = c.sample(t)
        x, y = forward_kinematics(q, c.a1, c.a2)
        assert np.hypot(x - 0.63, y - 0.0) == pytest.approx(0.1, abs=1e-12)
        expected = (0.63 + 0.1 * np.cos(0.5 * np.pi * t), 0.1 * np.sin(0.5 * np.pi * t))
        np.testing.assert_allclose((x, y), expected, atol=1e-12)
        assert q[1] < 0.0  # knee-negative branch


def test_derivatives_match_finite_differences() -> None:
    c = FootCircle()
    h = 1e-4
    for t in TIMES:
        q, qd, qdd = c.sample(t)
        qp, qdp, _ = c.sample(t + h)
        qm, qdm, _ = c.sample(t - h)
        np.testing.assert_allclose(qd, (qp - qm) / (2 * h), atol=1e-5)
        np.testing.assert_allclose(qdd, (qdp - qdm) / (2 * h), atol=1e-5)
        np.testing.assert_allclose(qdd, (qp - 2 * q + qm) / h**2, atol=1e-4)


def test_period_is_four_seconds() -> None:
    c = FootCircle()
    assert c.period_s == 4.0
    for t in (0.0, 0.37, 1.9, 3.3):
        for a, b in zip(c.sample(t), c.sample(t + 4.0), strict=False):
            np.testing.assert_allclose(a, b, atol=1e-12)
    q0, _, _ = c.sample(0.0)
    q2, _, _ = c.sample(2.0)
    assert np.max(np.abs(q0 - q2)) > 0.05  # half a period is a different point


def test_unreachable_circle_raises() -> None:
    with pytest.raises(ValueError, match="out of reach"):
        FootCircle(center_y=0.63).sample(0.0)
