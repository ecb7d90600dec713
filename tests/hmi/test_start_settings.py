"""A StartExercise request's values are checked against the hmi's declared
settings (rehab_hmi.core.settings) before anything is planned or changed; the
refused values come from the declarations themselves (tests/declared_values)."""
from __future__ import annotations

import dataclasses

import pytest
from declared_values import refused_numbers

from rehab_contracts.params import params_of
from rehab_hmi.core.settings import KEPT_WHEN_EMPTY, ExerciseSettings, PatientSettings, start_settings

PATIENT = {"patient_id": "Q1", "mass_kg": 70.0, "height_m": 1.7, "age_years": 40.0, "thigh_length_m": 0.0,
           "calf_length_m": 0.0, "side": "left", "muscle_tone": 1}
EXERCISE = {"exercise": "passive", "movement": "", "level": "", "rom_deg": [10.0, 50.0], "speed_deg_s": 15.0,
            "repetitions": 2, "load_kg": 0.0}
CURRENT = PatientSettings(patient_id="S2", mass_kg=80.0), ExerciseSettings(movement="hip_flexion", duration_s=30.0)


def test_a_request_merges_with_the_current_settings():
    patient, exercise = start_settings(PATIENT, EXERCISE, *CURRENT)
    assert patient == PatientSettings(**PATIENT)
    assert exercise.movement == "hip_flexion" and exercise.duration_s == 30.0   # kept: the request leaves them
    req = exercise.request()
    assert (req.exercise, req.rom_deg, req.speed_deg_s, req.repetitions) == ("passive", (10.0, 50.0), 15.0, 2)
    empty = {k: (0.0 if isinstance(v, float) else "") for k, v in PATIENT.items() if k in KEPT_WHEN_EMPTY}
    kept, _ = start_settings({**PATIENT, **empty}, EXERCISE, *CURRENT)
    assert all(getattr(kept, k) == getattr(CURRENT[0], k) for k in KEPT_WHEN_EMPTY)
    _, default_rom = start_settings(PATIENT, {**EXERCISE, "rom_deg": []}, *CURRENT)
    assert default_rom.request().rom_deg == ()


REQUEST_ROWS = [("patient", p) for p in params_of(PatientSettings) if not isinstance(p.default, str)] + \
               [("exercise", p) for p in params_of(ExerciseSettings)
                if not isinstance(p.default, str) and p.name != "duration_s"]


@pytest.mark.parametrize("part, p", REQUEST_ROWS, ids=lambda x: getattr(x, "name", x))
def test_every_declared_number_of_a_request_is_checked(part, p):
    """NaN, ±inf, out of range and a fraction for an integer: refused naming the field (0 for the
    weight, height and age is "not given": the current value stays)."""
    for bad in refused_numbers(p):
        if bad == 0 and p.name in KEPT_WHEN_EMPTY:
            assert getattr(start_settings({**PATIENT, p.name: 0.0}, EXERCISE, *CURRENT)[0], p.name) == \
                getattr(CURRENT[0], p.name)
            continue
        value = [10.0, bad] if isinstance(p.default, list) else bad
        patient = {**PATIENT, p.name: value} if part == "patient" else PATIENT
        exercise = {**EXERCISE, p.name: value} if part == "exercise" else EXERCISE
        with pytest.raises(ValueError, match=p.name):
            start_settings(patient, exercise, *CURRENT)


@pytest.mark.parametrize("field, value", [("exercise", "cartwheel"), ("movement", "ankle"), ("level", "extreme"),
                                          ("side", "middle"), ("rom_deg", ["10"])])
def test_a_name_outside_its_choices_is_refused(field, value):
    patient = {**PATIENT, field: value} if field in PATIENT else PATIENT
    exercise = {**EXERCISE, field: value} if field in EXERCISE else EXERCISE
    with pytest.raises(ValueError, match=field):
        start_settings(patient, exercise, *CURRENT)


def test_the_current_settings_are_not_changed_by_a_refused_request():
    before = [dataclasses.asdict(c) for c in CURRENT]
    with pytest.raises(ValueError):
        start_settings({**PATIENT, "mass_kg": float("nan")}, EXERCISE, *CURRENT)
    assert [dataclasses.asdict(c) for c in CURRENT] == before
