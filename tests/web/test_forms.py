"""rehab_hmi.web.forms: every field's bad input gets its own message; the rule engine's refusals their reason."""
from __future__ import annotations

import pytest

from rehab_hmi.core.profile import make_profile
from rehab_hmi.web.forms import exercise_form, offer, patient_form, profile_values

GOOD = {"patient_id": "W1", "name": "", "age_years": "40", "height_m": "1.75", "mass_kg": "70", "muscle_tone": "0",
        "side": "right", "thigh_length_m": "", "calf_length_m": ""}


def test_a_good_patient_form_gives_the_profile(rules):
    prof, res = patient_form(GOOD, rules)
    assert res.ok and prof.patient_id == "W1" and prof.mass_kg == 70.0 and prof.calf_m == pytest.approx(0.246 * 1.75)
    again, _ = patient_form(profile_values(prof), rules)
    assert again == prof


@pytest.mark.parametrize("key,value,says", [
    ("patient_id", "bad id!", "letters, digits"),
    ("age_years", "", "required"),
    ("age_years", "old", "number"),
    ("age_years", "250", "out of range"),
    ("height_m", "nan", "finite"),
    ("height_m", "-1", "positive"),
    ("mass_kg", "140", "out of range"),        # the device takes up to 100 kg
    ("muscle_tone", "2.5", "whole number"),
    ("muscle_tone", "7", "0..5"),
    ("side", "middle", "left or right"),
    ("thigh_length_m", "3", "out of range"),
    ("calf_length_m", "x", "number"),
    ("name", "a" * 101, "100 printable"),
])
def test_each_bad_patient_field_is_named_with_its_reason(rules, key, value, says):
    prof, res = patient_form(GOOD | {key: value}, rules)
    assert prof is None and set(res.errors) == {key}, res.errors
    assert says in res.errors[key]
    assert res.values[key] == value.strip()          # the form keeps what was typed


def test_several_bad_fields_are_reported_together(rules):
    _prof, res = patient_form(GOOD | {"age_years": "x", "height_m": "", "side": "up"}, rules)
    assert set(res.errors) == {"age_years", "height_m", "side"}


def test_the_offer_follows_the_muscle_tone_and_the_device(rules):
    spastic = make_profile(mass_kg=70, height_m=1.75, age_years=40, muscle_tone=0, patient_id="T0")
    off = offer(rules, spastic)
    assert "passive" in off.allowed and "isotonic" not in off.allowed
    assert set(off.allowed["passive"]) == {"knee_flexion", "hip_flexion", "hip_abduction"}
    why = {(ex, mv): r for ex, mv, r in off.refused}
    assert "Table 1" in why[("isotonic", "knee_flexion")]
    strong = make_profile(mass_kg=70, height_m=1.75, age_years=40, muscle_tone=4, patient_id="T4")
    off4 = offer(rules, strong)
    assert off4.allowed["isometric"] == ["knee_flexion"]           # isometric: the knee only
    assert "hip abduction passive only" in {(e, m): r for e, m, r in off4.refused}[("isotonic", "hip_abduction")]


EXERCISE = {"exercise": "passive", "movement": "knee_flexion", "level": "", "rom_start_deg": "10",
            "rom_end_deg": "60", "speed_deg_s": "20", "repetitions": "1", "load_kg": ""}


@pytest.mark.parametrize("key,value,says", [
    ("exercise", "dance", "choose one of"),
    ("movement", "elbow", "choose one of"),
    ("level", "extreme", "choose one of"),
    ("rom_start_deg", "ten", "number"),
    ("rom_end_deg", "", "both ROM angles"),
    ("speed_deg_s", "-3", "negative"),
    ("repetitions", "1.5", "whole number"),
    ("load_kg", "inf", "finite"),
])
def test_each_bad_exercise_field_is_named(rules, key, value, says):
    prof = make_profile(mass_kg=70, height_m=1.75, age_years=40, muscle_tone=4, patient_id="E4")
    spec, res = exercise_form(EXERCISE | {key: value}, rules, prof)
    assert spec is None and key in res.errors and says in res.errors[key], res.errors


@pytest.mark.parametrize("tone,change,says", [
    (0, {"exercise": "isotonic", "level": "low"}, "Table 1"),
    (4, {"exercise": "isometric", "movement": "hip_flexion"}, "knee only"),
    (0, {"rom_end_deg": "170"}, "Table 2"),
    (0, {"speed_deg_s": "500"}, "safety limit"),
    (4, {"exercise": "isotonic"}, "resistance level"),
    (4, {"exercise": "isometric", "load_kg": "0"}, "load"),
])
def test_the_rule_engine_refusals_come_back_with_the_reason(rules, tone, change, says):
    prof = make_profile(mass_kg=70, height_m=1.75, age_years=40, muscle_tone=tone, patient_id="R1")
    spec, res = exercise_form(EXERCISE | change, rules, prof)
    assert spec is None and not res.errors and says in res.refusal, res.refusal


def test_a_good_exercise_gives_the_plan(rules):
    prof = make_profile(mass_kg=70, height_m=1.75, age_years=40, muscle_tone=0, patient_id="G1")
    spec, res = exercise_form(EXERCISE, rules, prof)
    assert res.ok and spec.exercise == "passive" and spec.repetitions == 1


@pytest.mark.parametrize("key,value,says", [
    ("repetitions", "1" + "0" * 309, "at most"),           # was an OverflowError (a 500)
    ("repetitions", "7_0", "digits 0-9"),
    ("repetitions", "٧٠", "digits 0-9"),                    # Arabic-Indic digits
    ("speed_deg_s", "２０", "digits 0-9"),                   # fullwidth digits
    ("speed_deg_s", "1_0", "digits 0-9"),
    ("speed_deg_s", "0", "positive"),                       # zero is not the default: empty is
    ("repetitions", "0", "positive"),
    ("speed_deg_s", "1e999", "finite"),
])
def test_numbers_are_ascii_bounded_and_zero_is_an_error_where_it_is_one(rules, key, value, says):
    prof = make_profile(mass_kg=70, height_m=1.75, age_years=40, muscle_tone=0, patient_id="N1")
    spec, res = exercise_form(EXERCISE | {key: value}, rules, prof)
    assert spec is None and key in res.errors and says in res.errors[key], res.errors


def test_a_speed_too_slow_ever_to_progress_is_refused(rules):
    prof = make_profile(mass_kg=70, height_m=1.75, age_years=40, muscle_tone=0, patient_id="N2")
    for slow in ("1e-300", "0.001"):
        spec, res = exercise_form(EXERCISE | {"speed_deg_s": slow}, rules, prof)
        assert spec is None and "at least" in (res.refusal or ""), res
    spec, res = exercise_form(EXERCISE | {"speed_deg_s": "", "repetitions": ""}, rules, prof)
    assert res.ok and spec.repetitions == rules.data["defaults"]["repetitions"]     # empty: the defaults


@pytest.mark.parametrize("value", ["70", "٧٠", "7_0", "7e1"])
def test_patient_numbers_are_ascii(rules, value):
    prof, res = patient_form(GOOD | {"mass_kg": value}, rules)
    assert (prof is not None) == (value in ("70", "7e1")), res.errors


@pytest.mark.parametrize("mark", ["\u202a", "\u202b", "\u202c", "\u202d", "\u202e", "\u2066", "\u2067", "\u2068",
                                  "\u2069"])
def test_a_patient_name_may_not_turn_the_page_around(rules, mark):
    prof, res = patient_form(GOOD | {"name": f"Ada{mark}evil"}, rules)
    assert prof is None and "bidirectional" in res.errors["name"]
    prof, res = patient_form(GOOD | {"name": "Ümit عمر 李"}, rules)       # any script is fine
    assert prof is not None and prof.name == "Ümit عمر 李"
