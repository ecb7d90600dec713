"""The rule file: loaded, validated (schema, units, ranges) and applied;
bad files refused with the line and the reason (akdogan2011 Tables 1-2, 6-7,
section 5.3 rules)."""
from __future__ import annotations

import math

import pytest
from hmi_helpers import RULES

from rehab_hmi.core.rules import RuleError, RuleStore, load_rules, paper_to_si


def text() -> str:
    return RULES.read_text()


def test_table1_muscle_tone_to_exercises(rules):
    assert rules.exercises_for_tone(0)[0] == "passive" and rules.exercises_for_tone(1)[0] == "passive"
    assert "active_assistive" in rules.exercises_for_tone(2)
    assert "active" in rules.exercises_for_tone(3) and "isotonic" not in rules.exercises_for_tone(3)
    for tone in (4, 5):
        assert {"active", "isotonic", "isometric", "isokinetic"} <= set(rules.exercises_for_tone(tone))


def test_refusals_name_the_reason(rules):
    assert "Table 1" in rules.refusal(1, "isotonic", "knee_flexion")
    assert "knee only" in rules.refusal(4, "isometric", "hip_flexion")
    assert "abduction passive only" in rules.refusal(4, "isotonic", "hip_abduction")
    assert "unknown exercise" in rules.refusal(4, "yoga", "knee_flexion")
    assert rules.refusal(4, "isometric", "knee_flexion") is None
    assert rules.refusal(0, "passive", "hip_abduction") is None


def test_device_rom_and_actuators(rules):
    assert rules.device_rom_rad("knee_flexion") == pytest.approx((math.radians(-35), math.radians(90)))
    assert rules.actuator_torque_nm("hip_flexion") == pytest.approx(188.0)
    assert math.degrees(rules.actuator_speed_rad_s("knee_flexion")) == pytest.approx(360.0)


def test_level_impedance_in_si_at_the_sensor_radius(rules):
    imp = rules.impedance_si("knee_flexion", "level", "low", {"knee_flexion": 0.55})["knee_flexion"]
    # Kd 20 N/deg at r = 0.55 m -> 20 * 0.55^2 * 180/pi N m/rad; Md 4 kg -> 4 * 0.55^2 kg m^2
    assert imp.stiffness == pytest.approx(20 * 0.3025 * 180 / math.pi)
    assert imp.mass == pytest.approx(4 * 0.3025)
    assert imp.damping == 0.0
    vh = rules.impedance_si("knee_flexion", "level", "very_high", {"knee_flexion": 0.55})["knee_flexion"]
    assert vh.damping == pytest.approx(paper_to_si(10, 100, 1, 0.55).damping) and vh.damping > 0
    hip = rules.impedance_si("hip_flexion", "level", "high", {"hip_flexion": 0.3, "knee_flexion": 0.55})
    assert hip["hip_flexion"].mass == pytest.approx(75 * 0.09)  # Mdz 75 (rules, not Table 9's 500)
    with pytest.raises(ValueError, match="level"):
        rules.impedance_si("knee_flexion", "level", "extreme", {"knee_flexion": 0.55})


@pytest.mark.parametrize("old,new,line_has,reason", [
    ("md_kg: 8, kd_n_per_deg: 40", "md_kg: 8, kd_n_per_deg: 400", "isotonic_levels.knee_flexion.high.kd_n_per_deg",
     "outside the paper's explored range"),
    ("    force_limit: 2\n", "    force_limit: 3\n", "safety.events.force_limit", "stop category"),
    ("  max_patient_mass_kg: 100\n", "  max_patient_mass_kg: 100\n  colour: blue\n", "device.colour", "unknown key"),
    ("    knee_flexion: [-35, 90]\n", "    knee_flexion: [90, -35]\n", "device.rom_deg.knee_flexion", "below max"),
    ("    law: pid_gravity\n    description: \"PID", "    law: magic\n    description: \"PID", "exercises.passive.law",
     "unknown law"),
    ("    sensor: calf\n", "    sensor: ankle\n", "movements.knee_flexion.sensor", "sensor must be"),
    ("  speed_deg_s: {knee_flexion: 20,", "  speed_deg_s: {knee_flexion: -20,", "defaults.speed_deg_s.knee_flexion",
     "below the allowed minimum"),
    # the exercise engine's thresholds
    ("  rep_band_deg: 3.0", "  rep_band_deg: -3.0", "session.rep_band_deg", "below the allowed minimum"),
    ("  path_accel_deg_s2: 100", "  path_accel_deg_s2: 0", "session.path_accel_deg_s2", "must be > 0"),
    ("    hold_leave_speed_ratio: 0.5", "    hold_leave_speed_ratio: 0.99", "exercises.isokinetic.hold_leave_speed_ratio",
     "must not be above hold_enter_speed_ratio"),
    ("    release_s: 0.5", "    release_s: 600", "exercises.isometric.release_s", "above the allowed maximum"),
    ("  reinit_settle_s: 0.3", "  reinit_settle_s: 30", "safety.reinit_settle_s", "above the allowed maximum"),
    ("  taught_speed_window_s: 0.02", "  taught_speed_window_s: 0", "robototherapy.taught_speed_window_s",
     "must be > 0"),
])
def test_bad_rule_files_are_refused_with_line_and_reason(old, new, line_has, reason):
    src = text()
    assert old in src
    bad = src.replace(old, new, 1)
    with pytest.raises(RuleError) as ei:
        load_rules("bad.yaml", text=bad)
    e = ei.value
    assert line_has in e.path and reason in e.reason
    assert e.line is not None
    # the line points at (or just above) the offending text
    lines = bad.splitlines()
    key = line_has.split(".")[-1]
    assert any(key in lines[i] for i in range(max(0, e.line - 2), min(len(lines), e.line + 1))), (e.line, str(e))


@pytest.mark.parametrize("line,path", [
    ("    settle_s: 0.5 ", "exercises.passive.settle_s"),
    ("    end_reached_deg: 1.0 ", "exercises.active_assistive.end_reached_deg"),
    ("    resist_after_s: 0.1 ", "exercises.reactive.resist_after_s"),
    ("  path_settle_s: 0.2 ", "session.path_settle_s"),
    ("  stop_settle_s: 0.1 ", "safety.stop_settle_s"),
])
def test_a_missing_engine_threshold_is_refused(line, path):
    src = text()
    lines = [ln for ln in src.splitlines(keepends=True) if not ln.startswith(line)]
    assert len(lines) == len(src.splitlines()) - 1
    with pytest.raises(RuleError) as ei:
        load_rules("bad.yaml", text="".join(lines))
    assert ei.value.path == path and "missing" in ei.value.reason and ei.value.line is not None


def test_not_yaml_and_duplicate_keys_are_refused():
    with pytest.raises(RuleError, match="not valid YAML"):
        load_rules("x.yaml", text="study: [akdogan2011\n")
    with pytest.raises(RuleError, match="duplicate key"):
        load_rules("x.yaml", text=text().replace("version: 1\n", "version: 1\nversion: 1\n", 1))
    with pytest.raises(RuleError, match="empty"):
        load_rules("x.yaml", text="")


def test_the_store_keeps_the_last_valid_rules(tmp_path, rules):
    store = RuleStore(rules)
    bad = tmp_path / "bad.yaml"
    bad.write_text(text().replace("very_high: {md_kg: 10, kd_n_per_deg: 100", "very_high: {md_kg: -10, kd_n_per_deg: 100"))
    reason = store.reload(bad)
    assert reason and "bad.yaml:" in reason and "md_kg" in reason
    assert store.rules is rules
    good = tmp_path / "good.yaml"
    good.write_text(text().replace("teaching_weight_band_kg: 10", "teaching_weight_band_kg: 12"))
    assert store.reload(good) is None
    assert store.rules.data["robototherapy"]["teaching_weight_band_kg"] == 12
