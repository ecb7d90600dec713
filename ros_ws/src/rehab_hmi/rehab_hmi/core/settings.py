"""The hmi node's settings: its parameter table and the StartExercise
request's values, checked by the same declarations
(rehab_contracts.params.setting; the node's table is ``params_of`` of these).

- :class:`PatientSettings`: the patient (rehab_msgs/PatientProfile);
- :class:`ExerciseSettings`: the exercise the therapist asks for (ROM, speed,
  repetitions, load, duration) as :class:`~rehab_hmi.core.exercise_plan.ExerciseRequest`;
- :class:`HmiSettings`: the node's files and switches.

The declared ranges say what a value may be at all (finite, of its type,
not absurd); the clinical checks (Table 1, the device's ROM, the speed and
load limits, the profile's ranges) stay in :func:`~rehab_hmi.core.exercise_plan.plan_exercise`
and :func:`~rehab_hmi.core.profile.make_profile`, which refuse with the
paper's reason. Every settings class checks its fields when built
(:class:`~rehab_contracts.params.CheckedSettings`): a request whose value
is out of its declaration raises ValueError naming the field before anything
is planned or changed (:func:`start_settings`).
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

from rehab_contracts.params import CheckedSettings, setting
from rehab_hmi.core.exercise_plan import ExerciseRequest
from rehab_hmi.core.rules import EXERCISES, JOINTS, LEVELS

# the ROM's angles as a therapist may give them at all [deg] (the device's range is the rules')
ROM_LIMIT_DEG = 360.0


@dataclass(frozen=True)
class PatientSettings(CheckedSettings):
    patient_id: str = setting("patient", "pseudonymous patient id")
    mass_kg: float = setting(80.0, "patient weight [kg] (the device takes up to 100 kg)", 1.0, 500.0)
    height_m: float = setting(1.8, "patient height [m]", 0.1, 3.0)
    age_years: float = setting(30.0, "patient age [years]", 0.0, 200.0)
    thigh_length_m: float = setting(0.0, "thigh length [m]; 0 = Winter's table", 0.0, 2.0)
    calf_length_m: float = setting(0.0, "calf length to the sensor [m]; 0 = Winter's table", 0.0, 2.0)
    side: str = setting("right", "leg", choices=("left", "right"))
    muscle_tone: int = setting(0, "muscle tone score 0..5 (akdogan2011 Table 1)", 0, 10)


@dataclass(frozen=True)
class ExerciseSettings(CheckedSettings):
    exercise: str = setting("", "exercise to start at once; empty = wait for /rehab/hmi/start_exercise",
                            choices=("",) + EXERCISES)
    movement: str = setting("knee_flexion", "knee_flexion, hip_flexion or hip_abduction", choices=JOINTS)
    level: str = setting("", "isotonic resistance level: low, medium, high, very_high", choices=("",) + LEVELS)
    rom_deg: tuple[float, ...] = setting((0.0,), "therapist's ROM [start, end] in degrees; [0] = the rules' default",
                                         -ROM_LIMIT_DEG, ROM_LIMIT_DEG)
    speed_deg_s: float = setting(0.0, "speed [deg/s]; 0 = the rules' default", 0.0, 1000.0)
    repetitions: int = setting(0, "repetitions; 0 = the rules' default", 0, 1000)
    load_kg: float = setting(0.0, "isometric load [kg]", 0.0, 1000.0)
    duration_s: float = setting(0.0, "teach/active: how long the session watches [s]; 0 = by repetitions",
                                0.0, 1e5)

    def request(self) -> ExerciseRequest:
        """The plan's request; a ROM of [0] (or none) is the rules' default."""
        rom = tuple(self.rom_deg) if list(self.rom_deg) not in ([0.0], []) else ()
        return ExerciseRequest(self.exercise, self.movement, self.level, rom, float(self.speed_deg_s),
                               int(self.repetitions), float(self.load_kg), float(self.duration_s))


@dataclass(frozen=True)
class HmiSettings(CheckedSettings):
    rules_file: str = setting("", "rule file (YAML); empty = the shipped rules/akdogan2011.yaml")
    teaching_file: str = setting("", "replay/reactive: the stored teaching (JSON: t, q_deg, f_n, max_force_n)")
    results_file: str = setting("", "write the session's results (JSON) here when it finishes")
    tare: bool = setting(True, "tare the force sensors (/rehab/tare) before the session")
    idle_hold: bool = setting(False, "with no exercise, hold the limb where it is (its position is the "
                              "reference) until /rehab/hmi/start_exercise starts one: several exercises in one graph")


# the patient fields a request leaves as they are when it gives 0 or "" (the others it always sets)
KEPT_WHEN_EMPTY = ("patient_id", "mass_kg", "height_m", "age_years", "side")


def start_settings(patient: Mapping[str, Any], exercise: Mapping[str, Any], current_patient: PatientSettings,
                   current_exercise: ExerciseSettings) -> tuple[PatientSettings, ExerciseSettings]:
    """The patient and exercise of a StartExercise request (its fields by name), merged with the
    node's current settings: the patient's id, weight, height, age and side and the request's
    movement keep the current value when the request leaves them empty (0 or ""); the duration is
    always the node's (the service has no field for it). Raises ValueError naming the first field
    outside its declaration; nothing is changed then."""
    given = {k: v for k, v in patient.items() if not (k in KEPT_WHEN_EMPTY and not v)}
    ex = dict(exercise)
    if not ex.get("movement"):
        ex.pop("movement", None)
    ex.pop("duration_s", None)
    if "rom_deg" in ex:
        ex["rom_deg"] = tuple(ex["rom_deg"])
    return replace(current_patient, **given), replace(current_exercise, **ex)
