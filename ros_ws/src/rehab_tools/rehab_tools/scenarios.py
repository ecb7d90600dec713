"""The simulated patient (or therapist) a session on the simulated robot gets
by default, per exercise: what the plant's ``limb_scenario`` file holds
(rehab_hw_sim.core.limb_interaction). The same patients as ``rehab repro
akdogan2011``; a therapist may give their own file instead
(``rehab session start --scenario FILE``).
"""
from __future__ import annotations

import math

from rehab_hmi.core.exercise_plan import ExerciseSpec


def default_scenario(spec: ExerciseSpec) -> dict:
    ex, joint = spec.exercise, spec.joint
    a, b = (math.degrees(x) for x in spec.rom)
    speed = math.degrees(spec.speed)
    if ex == "passive" or ex == "replay":
        return {"patient": {"behaviour": "relaxed", "joint": joint}}
    if ex in ("active", "isotonic"):
        return {"patient": {"behaviour": "move", "joint": joint, "rom_deg": [a, b], "speed_deg_s": speed,
                            "repetitions": spec.repetitions,
                            "gravity_support": 1.0 - float(spec.rules.exercise(ex).get("limb_gravity", 0.0))}}
    if ex == "isokinetic":
        return {"patient": {"behaviour": "push", "joint": joint, "rom_deg": [a, b], "repetitions": spec.repetitions,
                            "gravity_support": 1.0, "push_nm": 20.0 if joint == "knee_flexion" else 40.0}}
    if ex == "isometric":
        return {"patient": {"behaviour": "hold", "joint": joint, "rom_deg": [a, b], "speed_deg_s": speed,
                            "kp_nm_rad": 1500, "kd_nm_s_rad": 40, "ki_nm_rad_s": 3000}}
    if ex == "active_assistive":
        return {"patient": {"behaviour": "reach", "joint": joint, "rom_deg": [a, b], "reach_deg": a + 2 * (b - a) / 3,
                            "speed_deg_s": 15, "gravity_support": 0.0, "kp_nm_rad": 300}}
    if ex == "teach":
        return {"patient": {"behaviour": "relaxed", "joint": joint},
                "therapist": {"joint": joint, "rom_deg": [a, b], "speed_deg_s": speed,
                              "repetitions": spec.repetitions}}
    if ex == "reactive":
        return {"patient": {"behaviour": "resist", "joint": joint, "resist_onset_s": 1.5, "resist_ramp_s": 1.0,
                            "resist_stiffness_nm_rad": 400, "max_torque_nm": 100,
                            "resist_direction": 1.0}}
    raise ValueError(f"no default scenario for {ex}")


def expected_duration_s(spec: ExerciseSpec) -> float:
    """Simulated time a session needs (the plant's duration)."""
    rom = abs(spec.rom[1] - spec.rom[0])
    stroke = 2 * rom / spec.speed + 2.0
    ex = spec.exercise
    if ex == "teach":
        return (spec.request.duration_s or spec.repetitions * stroke + 1.0) + 1.0
    if ex == "isometric":
        r = spec.rules.exercise("isometric")
        return spec.repetitions * (rom / spec.speed + r["load_delay_s"] + r["hold_s"] + 3.0) + 2.0
    if ex in ("replay", "reactive"):
        return spec.repetitions * stroke * 2 + 8.0
    return spec.request.duration_s or (spec.repetitions * stroke * 1.5 + 4.0)
