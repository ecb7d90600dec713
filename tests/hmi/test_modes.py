"""Every exercise mode's entry and exit conditions, on the in-process graph
(plant + limb scenario + controller core + the HMI's session), and the
refusals with their reasons (akdogan2011 section 5)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hmi_helpers import subject

from rehab_hmi.core.exercise_plan import ExerciseRequest, Refusal, plan_exercise
from rehab_tools.exercise_sim import simulate

KNEE = "knee_flexion"


def phases(res) -> list[str]:
    return [p["phase"] for p in res.results["metrics"]["phases"]]


@pytest.mark.parametrize("tone,req,match", [
    (1, ExerciseRequest("isotonic", KNEE, level="low"), "Table 1"),
    (4, ExerciseRequest("isometric", "hip_flexion", load_kg=4), "knee only"),
    (0, ExerciseRequest("replay", "hip_abduction"), "abduction passive only"),
    (4, ExerciseRequest("isotonic", KNEE), "resistance level"),
    (4, ExerciseRequest("isometric", KNEE, rom_deg=(20, 57.6)), "load"),
    (4, ExerciseRequest("isometric", KNEE, rom_deg=(20, 57.6), load_kg=50), "load"),
    (0, ExerciseRequest("passive", KNEE, rom_deg=(20, 100)), "Table 2"),
    (0, ExerciseRequest("passive", KNEE, speed_deg_s=500), "safety limit"),
    (0, ExerciseRequest("jogging", KNEE), "unknown exercise"),
    (0, ExerciseRequest("passive", "ankle"), "unknown movement"),
])
def test_refused_exercises_say_why(rules, tone, req, match):
    with pytest.raises(Refusal, match=match):
        plan_exercise(rules, subject(tone), req)


def test_isometric_load_is_the_papers_formula(rules):
    spec = plan_exercise(rules, subject(4), ExerciseRequest("isometric", KNEE, rom_deg=(20, 57.6), load_kg=4))
    assert spec.load_force_n == pytest.approx(4 * 9.81 * math.sin(math.radians(57.6)))   # eq. 15: 33.13 N
    assert spec.load_torque_nm == pytest.approx(-spec.load_force_n * 0.55)               # eq. 16, toward the start


def test_passive_moves_between_the_angles_and_never_past_them(rules):
    res = simulate(rules, subject(0), ExerciseRequest("passive", KNEE, rom_deg=(20, 80), speed_deg_s=20,
                                                      repetitions=1), {}, 20)
    r = res.results
    assert r["metrics"]["outcome"] == "completed" and r["repetitions"] == 1
    assert r["rom_max_deg"] > 79.5 and r["rom_min_deg"] < 20.5
    assert r["metrics"]["beyond_rom_deg"] < 0.5 and r["metrics"]["max_tracking_error_deg"] < 1.0
    assert np.degrees(res.qd[:, 2]).max() <= 80 + 1e-9 and np.degrees(res.qd[:, 2]).min() >= 20 - 1e-9
    assert 19.0 < r["peak_speed_deg_s"] < 21.5
    assert phases(res) == ["moving"]


def test_isometric_loads_only_at_the_limit_after_the_delay(rules):
    scen = {"patient": {"behaviour": "hold", "joint": KNEE, "rom_deg": [20, 57.6], "speed_deg_s": 20,
                        "kp_nm_rad": 1500, "kd_nm_s_rad": 40, "ki_nm_rad_s": 3000}}
    res = simulate(rules, subject(4), ExerciseRequest("isometric", KNEE, rom_deg=(20, 57.6), load_kg=4,
                                                      repetitions=1), scen, 20)
    m = res.results["metrics"]
    assert phases(res) == ["approach", "load", "release"]
    a = res.session.arrays()
    t_load = m["phases"][1]["t"]
    t_at = a["t"][np.flatnonzero(np.abs(np.degrees(a["q"]) - 57.6) <= 1.0)[0]]
    assert t_load - t_at >= 2.0 - 0.05          # load_delay_s after the limb reached the limit
    assert abs(m["mean_force_n"] - 33.13) < 0.02 * 33.13
    assert m["angle_change_deg"] < 1.0


def test_a_patient_who_never_reaches_the_limit_gets_no_load(rules):
    scen = {"patient": {"behaviour": "hold", "joint": KNEE, "rom_deg": [20, 45], "speed_deg_s": 20}}
    res = simulate(rules, subject(4), ExerciseRequest("isometric", KNEE, rom_deg=(20, 57.6), load_kg=4,
                                                      duration_s=6), scen, 10)
    assert phases(res) == ["approach"] and res.results["metrics"]["outcome"] == "timeout"


def isotonic_peak(rules, level, speed):
    scen = {"patient": {"behaviour": "move", "joint": KNEE, "rom_deg": [20, 80], "speed_deg_s": speed,
                        "repetitions": 1, "gravity_support": 0.0}}
    res = simulate(rules, subject(4), ExerciseRequest("isotonic", KNEE, level=level, rom_deg=(20, 80),
                                                      speed_deg_s=speed, repetitions=1), scen, 20)
    m = res.results["metrics"]
    assert m["outcome"] == "completed" and res.results["repetitions"] == 1
    return m["peak_force_positive_motion_n"]


def test_isotonic_very_high_resists_more_than_low(rules):
    assert isotonic_peak(rules, "very_high", 32) > isotonic_peak(rules, "low", 32) + 10


def test_isokinetic_holds_the_set_speed(rules):
    scen = {"patient": {"behaviour": "push", "joint": KNEE, "rom_deg": [20, 80], "push_nm": 20.0,
                        "gravity_support": 1.0}}
    res = simulate(rules, subject(4), ExerciseRequest("isokinetic", KNEE, rom_deg=(20, 80), speed_deg_s=20,
                                                      repetitions=1), scen, 20)
    m = res.results["metrics"]
    assert m["holding_s"] > 2.0 and 18.5 <= m["holding_speed_p5_deg_s"] and m["holding_speed_p95_deg_s"] <= 24
    # without the isokinetic resistance the same push goes much faster
    res2 = simulate(rules, subject(4), ExerciseRequest("active", KNEE, rom_deg=(20, 80), speed_deg_s=20,
                                                       repetitions=1), scen, 20)
    assert res2.results["peak_speed_deg_s"] > 40


def test_active_assistive_switches_where_the_force_crosses_zero(rules):
    scen = {"patient": {"behaviour": "reach", "joint": KNEE, "rom_deg": [0, 60], "reach_deg": 40, "speed_deg_s": 15,
                        "gravity_support": 0.0, "kp_nm_rad": 300}}
    res = simulate(rules, subject(2), ExerciseRequest("active_assistive", KNEE, rom_deg=(0, 60), repetitions=1),
                   scen, 20)
    r = res.results
    sw = r["metrics"]["switch"]
    assert phases(res) == ["impedance", "assist"] and not sw["reached"]
    assert abs(sw["push_n"]) < 1.0 and 37 < sw["q_deg"] < 42
    assert r["rom_max_deg"] >= 59.0 and abs(math.degrees(res.q[-1, 2])) < 1.0 and r["repetitions"] == 1


def test_teach_then_replay_then_reactive_stop(rules):
    th = {"therapist": {"joint": KNEE, "rom_deg": [20, 60], "speed_deg_s": 25, "repetitions": 1}}
    res = simulate(rules, subject(0, "T"), ExerciseRequest("teach", KNEE, rom_deg=(20, 60), duration_s=5), th, 10)
    rec = res.session.teaching_record()
    assert rec["max_position_deg"] > 59 and rec["min_position_deg"] < 21 and rec["max_force_n"] > 0
    assert len(rec["t"]) == pytest.approx(501, abs=3)   # 100 Hz
    rep = simulate(rules, subject(0, "R"), ExerciseRequest("replay", KNEE, rom_deg=(20, 60)), {}, 20, teaching=rec)
    assert rep.results["metrics"]["max_tracking_error_deg"] < 1.0 and rep.results["metrics"]["outcome"] == "completed"
    scen = {"patient": {"behaviour": "resist", "joint": KNEE, "resist_onset_s": 1.0, "resist_ramp_s": 0.5,
                        "resist_stiffness_nm_rad": 400, "max_torque_nm": 100, "resist_direction": 1.0}}
    rea = simulate(rules, subject(2, "X"), ExerciseRequest("reactive", KNEE, rom_deg=(20, 60)), scen, 20, teaching=rec)
    stops = rea.session.supervisor.history
    assert stops and stops[0].event == "taught_force_limit" and stops[0].category == 2
    events = [e.split(": ", 1)[-1] for e in rea.session.events]
    assert "drive" in events and "reinit" in events and events.index("drive") < events.index("reinit")
    assert rea.results["metrics"]["outcome"] == "stopped" and "re-initialised" in rea.session.reason
    assert abs(math.degrees(rea.q[-1, 2]) - rec["q_deg"][0]) < 1.0      # back at the taught start
    # a spasm resists the way back too: the robot does not drive against it past the device's force limit
    scen["patient"].update(resist_direction=0.0, resist_stiffness_nm_rad=3000.0, max_torque_nm=150.0)
    spasm = simulate(rules, subject(2, "Y"), ExerciseRequest("reactive", KNEE, rom_deg=(20, 60)), scen, 20,
                     teaching=rec)
    assert "aborted" in spasm.session.reason
    a = spasm.session.arrays()
    assert np.abs(a["push"][np.isin(a["phase"], ["reinit"])]).max() <= 150.0 + 5.0


def test_an_angle_limit_is_a_category_1_stop_then_brakes(rules):
    # with the law's ROM wall off (a rule copy), a patient pushing past the ROM by more than the margin
    import copy

    from rehab_hmi.core.rules import RuleBook

    r2 = RuleBook(copy.deepcopy(rules.data), "copy")
    r2.data["rom_wall"].update(stiffness_nm_rad=0.0, damping_nm_s_rad=0.0)
    scen = {"patient": {"behaviour": "push", "joint": KNEE, "rom_deg": [20, 80], "push_nm": 3.0,
                        "gravity_support": 1.0}}
    res = simulate(r2, subject(4), ExerciseRequest("active", KNEE, rom_deg=(20, 30), speed_deg_s=20,
                                                   repetitions=1), scen, 15)
    st = res.session.supervisor.history[0]
    assert st.event == "angle_limit" and st.category == 1
    assert any("emergency stop" in e[1] for e in res.safety_events)   # brakes after the controlled stop
    assert res.results["metrics"]["outcome"] == "stopped"
    # the same patient with the wall on: held at the ROM, no stop
    res = simulate(rules, subject(4), ExerciseRequest("active", KNEE, rom_deg=(20, 30), speed_deg_s=20,
                                                      repetitions=1, duration_s=4), scen, 15)
    assert not res.session.supervisor.history and res.results["metrics"]["beyond_rom_deg"] < 1.0


def test_a_passive_exercise_started_beyond_its_rom_brings_the_limb_in_first(rules):
    # the limb left at 59.3 deg by an earlier session (as on the screen after an e-stop), a ROM of 20..50 deg
    # with a 5 deg margin: the approach is not an angle-limit stop, the exercise then runs inside the ROM
    req = ExerciseRequest("passive", KNEE, rom_deg=(20, 50), speed_deg_s=30, repetitions=1)
    spec = plan_exercise(rules, subject(0), req)
    q0 = list(spec.start_pose())
    q0[spec.j] = math.radians(59.3)
    res = simulate(rules, subject(0), req, {}, 20, q0=q0)
    r = res.results
    assert not res.session.supervisor.history, res.session.supervisor.history
    assert r["metrics"]["outcome"] == "completed" and r["repetitions"] == 1
    after = res.t > res.t[np.argmax(np.degrees(res.q[:, spec.j]) < 50.0)]     # once inside the ROM
    assert np.degrees(res.q[after, 2]).max() < 50.0 + 1.0
