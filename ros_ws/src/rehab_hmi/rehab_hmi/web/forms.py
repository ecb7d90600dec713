"""The screen's forms, checked by the same code as the CLI: a patient
(rehab_hmi.core.profile.make_profile) and an exercise (the rule engine,
rehab_hmi.core.exercise_plan.plan_exercise). Errors come back per field,
so the page shows each next to its field; the rule engine's refusals come
back with their reasons (akdogan2011 Table 1, Table 2, the safety limits).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

from rehab_hmi.core.exercise_plan import ExerciseRequest, ExerciseSpec, Refusal, plan_exercise
from rehab_hmi.core.profile import ID_PATTERN, Profile, ProfileError, make_profile
from rehab_hmi.core.rules import EXERCISES, LEVELS, RuleBook

PATIENT_FIELDS = ("patient_id", "name", "age_years", "height_m", "mass_kg", "muscle_tone", "side",
                  "thigh_length_m", "calf_length_m")
EXERCISE_FIELDS = ("exercise", "movement", "level", "rom_start_deg", "rom_end_deg", "speed_deg_s", "repetitions",
                   "load_kg")
#: ProfileError messages start with the field's name (make_profile)
_PROFILE_PREFIX = (("patient id", "patient_id"), ("weight", "mass_kg"), ("height", "height_m"), ("age", "age_years"),
                   ("muscle tone", "muscle_tone"), ("side", "side"), ("thigh length", "thigh_length_m"),
                   ("calf length", "calf_length_m"), ("name", "name"))
_NUMBERS = {"age_years": "age", "height_m": "height", "mass_kg": "weight", "thigh_length_m": "thigh length",
            "calf_length_m": "calf length"}


#: a number as typed: ASCII digits only (no '_' separators, no other scripts' digits), an optional exponent
DECIMAL_RE = re.compile(r"^[+-]?([0-9]+(\.[0-9]*)?|\.[0-9]+)([eE][+-]?[0-9]{1,3})?$")
INTEGER_RE = re.compile(r"^[+-]?[0-9]+$")
#: the longest number a field takes (bounded before it is converted)
NUMBER_MAX_CHARS = 24


@dataclass
class FormResult:
    values: dict[str, str]
    errors: dict[str, str] = field(default_factory=dict)
    refusal: str | None = None

    @property
    def ok(self) -> bool:
        return not self.errors and self.refusal is None


def _number(values: dict[str, str], key: str, label: str, errors: dict[str, str], optional: bool = False,
            integer: bool = False) -> float | None:
    raw = (values.get(key) or "").strip()
    if not raw:
        if not optional:
            errors[key] = f"{label} is required"
        return None
    kind = "a whole number" if integer else "a number"
    if len(raw) > NUMBER_MAX_CHARS:
        errors[key] = f"{label} must be {kind} of at most {NUMBER_MAX_CHARS} characters"
        return None
    if not (INTEGER_RE if integer else DECIMAL_RE).fullmatch(raw):
        if not integer and raw.lower().lstrip("+-") in ("nan", "inf", "infinity"):
            errors[key] = f"{label} must be finite"
        else:
            errors[key] = f"{label} must be {kind} (digits 0-9), got {raw!r}"
        return None
    v = int(raw) if integer else float(raw)
    if not math.isfinite(v):
        errors[key] = f"{label} must be finite"
        return None
    return v


def patient_form(values: dict[str, str], rules: RuleBook, patient_id: str | None = None) \
        -> tuple[Profile | None, FormResult]:
    """A validated profile from the form's fields (`patient_id` fixed when editing), or the errors per field."""
    vals = {k: str(values.get(k, "")).strip() for k in PATIENT_FIELDS}
    if patient_id is not None:
        vals["patient_id"] = patient_id
    res = FormResult(vals)
    pid = vals["patient_id"] or None
    if pid is not None and not ID_PATTERN.match(pid):
        res.errors["patient_id"] = "patient id must be 1-32 letters, digits, '-' or '_'"
    nums = {k: _number(vals, k, label, res.errors, optional=k.endswith("length_m")) for k, label in _NUMBERS.items()}
    tone = _number(vals, "muscle_tone", "muscle tone", res.errors, integer=True)
    if vals["side"] not in ("left", "right"):
        res.errors["side"] = "side must be left or right"
    if res.errors:
        return None, res
    try:
        prof = make_profile(mass_kg=nums["mass_kg"], height_m=nums["height_m"], age_years=nums["age_years"],
                            muscle_tone=tone, side=vals["side"], name=vals["name"],
                            thigh_length_m=nums["thigh_length_m"], calf_length_m=nums["calf_length_m"],
                            patient_id=pid, max_mass_kg=rules.data["device"]["max_patient_mass_kg"])
    except ProfileError as exc:
        msg = str(exc)
        key = next((k for prefix, k in _PROFILE_PREFIX if msg.startswith(prefix)), "patient_id")
        res.errors[key] = msg
        return None, res
    return prof, res


def profile_values(p: Profile) -> dict[str, str]:
    """A stored profile as the form's fields (for editing)."""
    d = p.as_dict()
    return {k: ("" if k.endswith("length_m") and not d[k] else str(d[k])) for k in PATIENT_FIELDS}


@dataclass
class Offer:
    """What the new-session page offers a patient: the allowed (exercise, movement) pairs, and why the others
    are refused."""
    allowed: dict[str, list[str]]            # exercise -> movements
    refused: list[tuple[str, str, str]]      # (exercise, movement, reason)
    levels: tuple[str, ...]
    defaults: dict[str, dict]                # movement -> rom_deg, speed_deg_s; repetitions
    device_rom_deg: dict[str, tuple[float, float]]


def offer(rules: RuleBook, prof: Profile, exercises: tuple[str, ...] = EXERCISES) -> Offer:
    allowed: dict[str, list[str]] = {}
    refused = []
    for ex in exercises:
        for mv in rules.data["movements"]:
            reason = rules.refusal(prof.muscle_tone, ex, mv)
            if reason is None:
                allowed.setdefault(ex, []).append(mv)
            else:
                refused.append((ex, mv, reason))
    d = rules.data["defaults"]
    defaults = {mv: {"rom_deg": list(d["rom_deg"][mv]), "speed_deg_s": d["speed_deg_s"][mv]}
                for mv in rules.data["movements"]}
    rom = {mv: tuple(rules.data["device"]["rom_deg"][rules.movement(mv)["joint"]]) for mv in rules.data["movements"]}
    return Offer(allowed, refused, LEVELS, defaults | {"repetitions": d["repetitions"]}, rom)


def exercise_form(values: dict[str, str], rules: RuleBook, prof: Profile, exercises: tuple[str, ...] = EXERCISES) \
        -> tuple[ExerciseSpec | None, FormResult]:
    """The exercise the form asks for, planned by the rule engine; errors per field, or the engine's refusal."""
    vals = {k: str(values.get(k, "")).strip() for k in EXERCISE_FIELDS}
    res = FormResult(vals)
    if vals["exercise"] not in exercises:
        res.errors["exercise"] = f"choose one of {', '.join(exercises)}"
    if vals["movement"] not in rules.data["movements"]:
        res.errors["movement"] = f"choose one of {', '.join(rules.data['movements'])}"
    if vals["level"] and vals["level"] not in LEVELS:
        res.errors["level"] = f"choose one of {', '.join(LEVELS)}"
    a = _number(vals, "rom_start_deg", "ROM start", res.errors, optional=True)
    b = _number(vals, "rom_end_deg", "ROM end", res.errors, optional=True)
    if (a is None) != (b is None) and not res.errors.get("rom_start_deg") and not res.errors.get("rom_end_deg"):
        res.errors["rom_end_deg" if b is None else "rom_start_deg"] = "give both ROM angles, or neither (defaults)"
    speed = _number(vals, "speed_deg_s", "speed", res.errors, optional=True)
    reps = _number(vals, "repetitions", "repetitions", res.errors, optional=True, integer=True)
    load = _number(vals, "load_kg", "load", res.errors, optional=True)
    for key, v in (("speed_deg_s", speed), ("repetitions", reps), ("load_kg", load)):
        if v is not None and v < 0:
            res.errors[key] = f"{key.split('_')[0]} must not be negative"
        elif v == 0 and key != "load_kg":     # empty means the default; zero is no speed and no repetition
            res.errors[key] = f"{key.split('_')[0]} must be positive (leave it empty for the default)"
    if res.errors:
        return None, res
    req = ExerciseRequest(vals["exercise"], vals["movement"], vals["level"], (a, b) if a is not None else (),
                          speed or 0.0, int(reps or 0), load or 0.0)
    try:
        spec = plan_exercise(rules, prof, req)
    except Refusal as exc:
        res.refusal = str(exc)
        return None, res
    return spec, res
