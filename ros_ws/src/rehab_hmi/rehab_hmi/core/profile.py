"""The patient profile the therapist enters (akdogan2011 section 3.2: age,
height, weight, limb lengths), validated before anything uses it.

Pseudonymous: the id is random (``P-`` + 8 hex digits) unless given; the
name is optional. Limb lengths default to Winter's table (0.245 H thigh,
0.246 H calf) as the Physiotherobot model does; a measured length overrides
it. Ranges: the device takes patients up to 100 kg (section 3.1.2.1); the
others are plausibility bounds of ours.
"""
from __future__ import annotations

import math
import re
import secrets
import unicodedata
from dataclasses import asdict, dataclass

MASS_RANGE_KG = (20.0, 100.0)
HEIGHT_RANGE_M = (1.0, 2.2)
AGE_RANGE_Y = (1.0, 120.0)
THIGH_RANGE_M = (0.2, 0.7)
CALF_RANGE_M = (0.2, 0.8)
SIDES = ("left", "right")
ID_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]{0,31}$")
NAME_MAX_CHARS = 100
#: the bidirectional embeddings, overrides and isolates (U+202A-202E, U+2066-2069): in a name they would
#: flip the text around it on a page or in a terminal
BIDI_CONTROLS = frozenset(chr(c) for c in (*range(0x202A, 0x202F), *range(0x2066, 0x206A)))


class ProfileError(ValueError):
    """Patient data that cannot be used (the message says which and why)."""


@dataclass(frozen=True)
class Profile:
    patient_id: str
    mass_kg: float
    height_m: float
    age_years: float
    muscle_tone: int
    side: str = "right"
    name: str = ""
    thigh_length_m: float = 0.0   # 0 = Winter's table
    calf_length_m: float = 0.0

    @property
    def thigh_m(self) -> float:
        return self.thigh_length_m or 0.245 * self.height_m

    @property
    def calf_m(self) -> float:
        return self.calf_length_m or 0.246 * self.height_m

    def as_dict(self) -> dict:
        return asdict(self)


def new_patient_id() -> str:
    return "P-" + secrets.token_hex(4)


def _num(name: str, value, lo: float, hi: float, unit: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ProfileError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ProfileError(f"{name} must be finite, got {value!r}")
    if v <= 0 and lo > 0:
        raise ProfileError(f"{name} must be positive, got {v:g} {unit}")
    if not lo <= v <= hi:
        raise ProfileError(f"{name} {v:g} {unit} is out of range {lo:g}..{hi:g} {unit}")
    return v


def make_profile(*, mass_kg, height_m, age_years, muscle_tone, side="right", name="", thigh_length_m=None,
                 calf_length_m=None, patient_id: str | None = None, max_mass_kg: float = MASS_RANGE_KG[1]) -> Profile:
    """A validated profile; raises ProfileError with the reason."""
    pid = patient_id or new_patient_id()
    if not ID_PATTERN.match(pid):
        raise ProfileError(f"patient id {pid!r} must be 1-32 letters, digits, '-' or '_'")
    mass = _num("weight", mass_kg, MASS_RANGE_KG[0], min(MASS_RANGE_KG[1], max_mass_kg), "kg")
    height = _num("height", height_m, *HEIGHT_RANGE_M, "m")
    age = _num("age", age_years, *AGE_RANGE_Y, "years")
    try:
        tone = int(muscle_tone)
    except (TypeError, ValueError):
        raise ProfileError(f"muscle tone must be an integer score 0..5, got {muscle_tone!r}") from None
    if tone != muscle_tone and not isinstance(muscle_tone, str) or not 0 <= tone <= 5:
        raise ProfileError(f"muscle tone must be an integer score 0..5 (akdogan2011 Table 1), got {muscle_tone!r}")
    if side not in SIDES:
        raise ProfileError(f"side must be left or right, got {side!r}")
    thigh = _num("thigh length", thigh_length_m, *THIGH_RANGE_M, "m") if thigh_length_m else 0.0
    calf = _num("calf length", calf_length_m, *CALF_RANGE_M, "m") if calf_length_m else 0.0
    if name and (len(name) > NAME_MAX_CHARS or any(unicodedata.category(ch) == "Cc" for ch in name)):
        raise ProfileError(f"name must be at most {NAME_MAX_CHARS} printable characters")
    if name and any(ch in BIDI_CONTROLS for ch in name):
        raise ProfileError("name must not hold a bidirectional override or isolate (U+202A-202E, U+2066-2069): "
                           "it would flip the text around it")
    return Profile(pid, mass, height, age, tone, side, name or "", thigh, calf)
