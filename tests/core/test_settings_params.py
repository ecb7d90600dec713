"""The settings dataclasses are the one source of their nodes' parameters
(rehab_contracts.params.setting / params_of / settings_from)."""
from __future__ import annotations

import dataclasses
import importlib
import math
from types import SimpleNamespace

import pytest
from declared_values import refused_numbers

from rehab_contracts.common_params import RATE_HZ
from rehab_contracts.params import CheckedSettings, Param, parameter_guard, params_of, setting, settings_from
from rehab_control.core.controller_core import ControllerSettings
from rehab_control.core.interpolation.plan_stream import PlanSettings
from rehab_control.core.laws import LAWS
from rehab_control.core.pstil.evaluator import PstilSettings
from rehab_control.core.reference_stream import StreamSettings
from rehab_hmi.core.settings import ExerciseSettings, HmiSettings, PatientSettings
from rehab_hw_sim.core.simulation import PlantConfig


@dataclasses.dataclass
class Demo:
    gain: float = setting(2.5, "a gain [N m/rad]", 0.0, 10.0)
    pair: tuple[float, float] = setting((1.0, 2.0), "a pair")
    count: int = setting(3, "a count", 1, 9, name="demo_count")
    internal: float = 0.1   # not a parameter


def test_params_of_takes_default_meaning_range_and_name():
    table = {p.name: p for p in params_of(Demo)}
    assert sorted(table) == ["demo_count", "gain", "pair"]
    assert table["gain"] == Param("gain", 2.5, "a gain [N m/rad]", 0.0, 10.0)
    assert table["pair"].default == [1.0, 2.0]          # a list parameter
    assert table["demo_count"].min == 1 and table["demo_count"].max == 9
    assert table["gain"].check(11.0) and table["gain"].check(5.0) is None


def test_settings_from_round_trips_and_converts():
    values = {"gain": 4, "pair": [3.0, 4.0], "demo_count": 7, "unrelated": "x"}
    d = settings_from(Demo, values)
    assert d == Demo(gain=4.0, pair=(3.0, 4.0), count=7)
    assert isinstance(d.gain, float) and isinstance(d.pair, tuple)
    assert settings_from(Demo, {}) == Demo()                        # missing: the field's default
    assert settings_from(Demo, values, gain=9.0, internal=0.5).gain == 9.0


#: every node table built from settings dataclasses, with those dataclasses
NODE_SETTINGS = [
    ("rehab_control.controller_node", ControllerSettings),
    *[("rehab_control.controller_node", law.Settings) for law in LAWS.values()],
    *[("rehab_control.interpolator_node", f.default_factory) for f in dataclasses.fields(StreamSettings)],
    ("rehab_control.pstil_evaluator_node", PstilSettings),
    ("rehab_hw_sim.plant_parameters", PlantConfig),
    *[("rehab_hmi.hmi_node", s) for s in (HmiSettings, PatientSettings, ExerciseSettings)],
]
LOOP_TABLES = ["rehab_control.controller_node", "rehab_control.interpolator_node",
               "rehab_control.pstil_evaluator_node", "rehab_hw_sim.plant_parameters", "rehab_hmi.hmi_node"]


@pytest.mark.parametrize("module, settings", NODE_SETTINGS, ids=lambda x: getattr(x, "__name__", x))
def test_node_tables_take_the_settings_fields(module, settings):
    """Every setting field is a parameter of the node with the field's default,
    the table names no parameter twice, and the declared defaults give back
    the dataclass's defaults."""
    table = importlib.import_module(module).PARAMETERS
    names = [p.name for p in table]
    assert len(names) == len(set(names)), "a parameter is declared twice"
    by_name = {p.name: p for p in table}
    fields = params_of(settings)
    assert fields, "the settings dataclass declares no parameters"
    for p in fields:
        assert by_name[p.name] == p
    defaults = {p.name: p.default for p in table}
    assert settings_from(settings, defaults) == settings()


@pytest.mark.parametrize("module", LOOP_TABLES)
def test_the_shared_rows_are_the_shared_declaration(module):
    """rate_hz and wait_subscribers: declared once (rehab_contracts.common_params)."""
    by_name = {p.name: p for p in importlib.import_module(module).PARAMETERS}
    assert by_name["rate_hz"] is RATE_HZ
    w = by_name["wait_subscribers"]
    assert (w.min, w.max, w.description.startswith("hold ")) == (0, 100, True)


NUMERIC_ROWS = [(m, p) for m in LOOP_TABLES for p in importlib.import_module(m).PARAMETERS
                if not p.read_only and not isinstance(p.default, (bool, str))
                and (not isinstance(p.default, list) or not p.default or not isinstance(p.default[0], str))]


@pytest.mark.parametrize("module, p", NUMERIC_ROWS, ids=lambda x: getattr(x, "name", x))
def test_a_parameter_set_at_run_time_is_checked_against_its_declaration(module, p):
    """``ros2 param set`` goes through parameter_guard: wrong type, NaN, inf
    and out-of-range values are refused with the parameter's name; the
    default is taken."""
    seen: list[dict] = []
    guard = parameter_guard(importlib.import_module(module).PARAMETERS, lambda c: seen.append(c))
    for value in [[v] if isinstance(p.default, list) else v for v in refused_numbers(p)] + ["x"]:
        result = guard([SimpleNamespace(name=p.name, value=value)])
        assert not result.successful and p.name in result.reason, (value, result.reason)
    assert not seen
    assert guard([SimpleNamespace(name=p.name, value=p.default)]).successful and seen


def test_inconsistent_settings_are_refused():
    with pytest.raises(ValueError, match="three methods"):
        settings_from(PlanSettings, {"dynamic_methods": ["lspb", "linear"]})
    with pytest.raises(ValueError, match="pedal_bias_n"):
        settings_from(PlantConfig, {"pedal_bias_n": [1.0]})


def test_a_value_is_taken_as_its_declared_type_or_refused():
    count = Param("count", 80, "a count", 1, 1000)
    assert count.accept(80.0) == 80 and isinstance(count.accept(80.0), int)
    for bad in (80.5, math.inf, math.nan, True, "80", 0, 2000):
        with pytest.raises(ValueError, match="count"):
            count.accept(bad)
    gain = Param("gain", [16.0], "a gain per joint", 0.0, 1e7)
    assert gain.accept(3) == [3.0] and gain.accept((1, 2.5)) == [1.0, 2.5]
    for bad in ([1.0, math.nan], [1e12], ["1"], [False]):
        with pytest.raises(ValueError, match="gain"):
            gain.accept(bad)
    names = Param("methods", ["lspb"], "methods", choices=("lspb", "linear"))
    assert names.accept(("linear",)) == ["linear"]
    with pytest.raises(ValueError, match="methods"):
        names.accept([1.0])


@dataclasses.dataclass(frozen=True)
class Checked(CheckedSettings):
    gain: float = setting(2.5, "a gain", 0.0, 10.0)
    pair: tuple[float, ...] = setting((1.0,), "a pair", -1.0, 1.0)


def test_checked_settings_refuse_a_bad_field_however_they_are_built():
    assert Checked(gain=3).gain == 3
    for kwargs in ({"gain": 11.0}, {"gain": math.nan}, {"gain": "2"}, {"pair": (0.5, 2.0)}):
        with pytest.raises(ValueError, match=next(iter(kwargs))):
            Checked(**kwargs)
    with pytest.raises(ValueError, match="gain"):
        settings_from(Checked, {"gain": -1.0})
