"""Every law parameter, checked where a value enters: one test per declared
field of every law's settings, generated from the declarations themselves
(rehab_control.core.laws: LAWS[name].Settings). A value of the wrong type,
out of its range, NaN or infinite is refused with the parameter's name and
the previous law keeps running unchanged; an in-range value is taken."""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from declared_values import accepted_value, refused_values

from rehab_contracts.params import Param, params_of
from rehab_contracts.robot_model import RobotModel
from rehab_control.core.controller_core import ControllerCore, ControllerSettings
from rehab_control.core.laws import LAW_PARAMETERS, LAWS, law_settings

URDF = Path(__file__).resolve().parents[2] / "ros_ws" / "src" / "rehab_hw_sim" / "urdf" / "zhang2011_leg.urdf"
LEG = RobotModel.from_urdf_file(URDF)
Q, V = np.array([0.49, -0.99]), np.array([0.3, -0.2])
QD, VD, AD = np.array([0.5, -1.0]), np.array([0.2, -0.1]), np.array([0.1, 0.3])
FORCE = np.array([2.0, 0.0, -5.0])


def fields() -> list[tuple[str, Param]]:
    """(law, declaration) of every settings field of every law."""
    return [(name, p) for name, law in sorted(LAWS.items()) for p in params_of(law.Settings)]


def core() -> ControllerCore:
    return ControllerCore(LEG, settings=ControllerSettings(compensate_voluntary=False))


def torque(c: ControllerCore, t: float = 0.0) -> np.ndarray:
    return c.step(t, 1e-3, Q, V, QD, VD, AD, FORCE).tau


def test_every_law_has_settings_with_declared_fields():
    assert len(fields()) >= 30
    names = [p.name for p in LAW_PARAMETERS]
    assert len(names) == len(set(names))
    for law in LAWS.values():
        assert dataclasses.is_dataclass(law.Settings) and params_of(law.Settings)
        assert law(LEG, law.Settings()).name == law.name   # LAWS[name](model, settings)


@pytest.mark.parametrize("law, p", fields(), ids=lambda x: x if isinstance(x, str) else x.name)
def test_a_bad_value_is_refused_and_the_previous_law_kept(law, p):
    for what, value in refused_values(p):
        c = core()
        before = torque(c)
        with pytest.raises(ValueError, match=p.name):
            c.select(law, {p.name: value})
        assert c.law_name == "computed_torque", what
        ref = core()
        torque(ref)
        assert np.array_equal(torque(c, 1e-3), torque(ref, 1e-3)), what   # the old law, untouched
        assert np.all(np.isfinite(before))
        # the settings dataclass refuses it too, however it is built
        bad = tuple(value) if isinstance(value, list) else value
        with pytest.raises(ValueError, match=p.name):
            LAWS[law].Settings(**{p.name: bad})


@pytest.mark.parametrize("law, p", fields(), ids=lambda x: x if isinstance(x, str) else x.name)
def test_an_in_range_value_is_taken(law, p):
    c = core()
    value = accepted_value(p)
    c.select(law, {p.name: value})
    assert c.law_name == law
    got = getattr(c.law.settings, p.name)
    assert (list(got) if isinstance(got, tuple) else got) == value
    assert np.all(np.isfinite(torque(c)))
    # the same value by the typed path
    assert law_settings(law, {p.name: value}) == c.law.settings


def test_the_named_cases_of_the_review():
    """kp 1e12 (declared max 1e7), rbf_centers NaN, sl_rbf_count = inf (was an OverflowError)."""
    for law, changes, name in (("pd_gravity", {"kp": [1e12]}, "kp"),
                               ("computed_torque_rbf", {"rbf_centers": [math.nan]}, "rbf_centers"),
                               ("slotine_li_rbf", {"sl_rbf_count": math.inf}, "sl_rbf_count")):
        c = core()
        with pytest.raises(ValueError, match=name):
            c.select(law, changes)
        assert c.law_name == "computed_torque"


def test_a_refused_change_keeps_the_values_set_so_far():
    c = core()
    c.select("pd_gravity", {"kp": [40.0, 30.0]})
    with pytest.raises(ValueError):
        c.select("pd_gravity", {"kp": [50.0], "kv": [math.nan]})
    assert c.law.settings.kp == (40.0, 30.0) and c.values["kp"] == [40.0, 30.0]
    c.select("computed_torque")          # a switch takes the values set so far
    assert c.law.settings.kp == (40.0, 30.0)


def test_an_unknown_parameter_or_law_is_refused():
    c = core()
    with pytest.raises(ValueError, match="no_such_gain"):
        c.select("pd", {"no_such_gain": 1.0})
    with pytest.raises(ValueError, match="unknown law"):
        c.select("telepathy")
    assert c.law_name == "computed_torque"
