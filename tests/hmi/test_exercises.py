"""The exercise engine as a registry of one class per exercise: every rules
exercise has one, its phases are the recorded names, and its thresholds are
the rules' (a changed rule changes what the session does)."""
from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from hmi_helpers import subject

from rehab_contracts.robot_model import RobotModel
from rehab_hmi.core.exercise_plan import ExerciseRequest, plan_exercise
from rehab_hmi.core.exercise_session import ExerciseSession
from rehab_hmi.core.exercises import EXERCISES, Phase
from rehab_hmi.core.rules import EXERCISES as RULE_EXERCISES
from rehab_hmi.core.rules import RuleBook
from rehab_hw_sim.core.physiotherobot import physiotherobot_urdf

MODEL = RobotModel.from_urdf_string(physiotherobot_urdf(80, 1.8, None, 0.55, split=True))
KNEE = "knee_flexion"
NO_FORCE = {"thigh": np.zeros(3), "calf": np.zeros(3)}


def test_every_exercise_of_the_rules_has_one_engine_class():
    assert set(EXERCISES) == set(RULE_EXERCISES)
    assert all(cls.name == name for name, cls in EXERCISES.items())


def test_phases_read_and_record_as_their_names():
    assert f"{Phase.TO_START}" == str(Phase.TO_START) == "to_start" and Phase("reinit") is Phase.REINIT


def follow(rules, request: ExerciseRequest, tone: int = 0, seconds: float = 30.0) -> ExerciseSession:
    """Drive a session with a limb that follows the reference exactly, no force on the sensors."""
    spec = plan_exercise(rules, subject(tone), request)
    s = ExerciseSession(spec, MODEL, 0.001)
    s.supervisor.tared = True
    q = np.array(spec.start_pose())
    out = s.start(0.0, q)
    for k in range(1, int(seconds / 0.001)):
        out = s.step(k * 0.001, out.reference[0], out.reference[1], NO_FORCE)
        if out.finished:
            break
    return s


def finish_time(s: ExerciseSession) -> float:
    return float(s.arrays()["t"][-1])


def changed(rules, section: tuple, value) -> RuleBook:
    r = RuleBook(copy.deepcopy(rules.data), "copy")
    node = r.data
    for key in section[:-1]:
        node = node[key]
    node[section[-1]] = value
    return r


def test_passive_settles_for_the_rules_settle_time(rules):
    req = ExerciseRequest("passive", KNEE, rom_deg=(20, 40), speed_deg_s=20, repetitions=1)
    base = follow(rules, req)
    longer = follow(changed(rules, ("exercises", "passive", "settle_s"), 1.5), req)
    assert base.outcome == longer.outcome == "completed"
    assert finish_time(longer) - finish_time(base) == pytest.approx(1.0, abs=2e-3)


def test_passive_paths_blend_at_the_rules_acceleration(rules):
    req = ExerciseRequest("passive", KNEE, rom_deg=(20, 40), speed_deg_s=20, repetitions=1)
    a = follow(rules, req).arrays()
    slow = follow(changed(rules, ("session", "path_accel_deg_s2"), 50.0), req).arrays()
    acc = np.degrees(np.abs(np.diff(a["qd"], 2))) / 1e-6
    acc_slow = np.degrees(np.abs(np.diff(slow["qd"], 2))) / 1e-6
    assert acc.max() == pytest.approx(100.0, rel=0.02) and acc_slow.max() == pytest.approx(50.0, rel=0.02)


def test_replay_waits_the_rules_settle_time_at_the_taught_start(rules):
    # a taught force well above the limb's weight (which the sensor reads under position control)
    teaching = {"t": [0.0, 1.0, 2.0], "q_deg": [30.0, 40.0, 30.0], "f_n": [0.0, 100.0, 0.0]}

    def replay_start(r) -> float:
        spec = plan_exercise(r, subject(0), ExerciseRequest("replay", KNEE, rom_deg=(20, 60), repetitions=1))
        s = ExerciseSession(spec, MODEL, 0.001, teaching)
        s.supervisor.tared = True
        out = s.start(0.0, np.array(spec.start_pose()))
        k = 0
        while s.phase != Phase.REPLAY and k < 10000:
            k += 1
            out = s.step(k * 0.001, out.reference[0], out.reference[1], NO_FORCE)
        assert s.phase == Phase.REPLAY, s.events
        return k * 0.001

    assert replay_start(changed(rules, ("session", "path_settle_s"), 0.7)) - replay_start(rules) == \
        pytest.approx(0.5, abs=2e-3)


def test_the_taught_force_limit_has_the_rules_floor(rules):
    teaching = {"t": [0.0, 1.0], "q_deg": [30.0, 40.0], "f_n": [0.0, 0.1]}
    spec = plan_exercise(rules, subject(0), ExerciseRequest("replay", KNEE, rom_deg=(20, 60)))
    s = ExerciseSession(spec, MODEL, 0.001, teaching)
    margin = rules.data["robototherapy"]["force_limit_margin"]
    assert s.taught_force_limit == pytest.approx(margin * rules.data["robototherapy"]["min_taught_force_n"])
    r2 = changed(rules, ("robototherapy", "min_taught_force_n"), 4.0)
    s2 = ExerciseSession(plan_exercise(r2, subject(0), ExerciseRequest("replay", KNEE, rom_deg=(20, 60))), MODEL,
                         0.001, teaching)
    assert s2.taught_force_limit == pytest.approx(margin * 4.0)


def test_a_repetition_counts_within_the_rules_band(rules):
    """An active session whose limb stops 2 deg short of the far end: a repetition with the 3 deg band,
    none with a 1 deg band."""
    def reps(r) -> int:
        spec = plan_exercise(r, subject(4), ExerciseRequest("active", KNEE, rom_deg=(20, 60), repetitions=1,
                                                              duration_s=5))
        s = ExerciseSession(spec, MODEL, 0.001)
        s.supervisor.tared = True
        q = np.array(spec.start_pose())
        s.start(0.0, q)
        for k in range(1, 4000):
            t = k * 0.001
            qj = math.radians(20 + 38 * math.sin(math.pi * min(t, 2.0) / 2.0))   # 20 -> 58 -> 20 deg
            q[spec.j] = qj
            s.step(t, q, np.zeros(3), NO_FORCE)
        return s.reps

    assert reps(rules) == 1
    assert reps(changed(rules, ("session", "rep_band_deg"), 1.0)) == 0
