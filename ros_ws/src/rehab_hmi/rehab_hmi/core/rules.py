"""The akdogan2011 rule base as data: loading and look-ups (the file's schema
and its validation: :mod:`rehab_hmi.core.rule_schema`).

The rules live in ``rules/akdogan2011.yaml`` (installed to the package share):
muscle tone -> exercises (Table 1), the device's ROM (Table 2) and actuators
(Tables 3-4), the movements and what each can do (section 4: isometric knee
only, abduction passive only), the isotonic resistance levels (section 5.3
rules), the robototherapy impedance (last columns of Tables 6-7), the laws,
gains and thresholds per exercise, the exercise engine's own thresholds
(``session``), and the safety supervisor's limits and stop categories.
Everything is validated on load, one section at a time (schema, units in
the key names, ranges); a bad file raises :class:`RuleError` naming the file, the
line and the reason, and :class:`RuleStore` keeps the last valid rules.

Units: the file speaks the paper's units at the edge (degrees, N/deg,
N s/deg, kg); :meth:`RuleBook.impedance_si` converts the paper's impedance at
the sensor radius r to joint space SI (Md r^2 [kg m^2], Kd r^2 180/pi
[N m/rad], Dd r^2 180/pi [N m s/rad]).
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from rehab_hmi.core.rule_schema import (
    DEG,
    EXERCISES,
    JOINTS,
    LAWS,
    LEVELS,
    MIN_SPEED_DEG_S,
    SENSORS,
    STOP_EVENTS,
    RuleError,
    parse_with_lines,
    validate,
)

__all__ = ["DEG", "EXERCISES", "JOINTS", "LAWS", "LEVELS", "MIN_SPEED_DEG_S", "SENSORS", "STOP_EVENTS",
           "JointImpedance", "RuleBook", "RuleError", "RuleStore", "default_rules_path", "load_rules", "paper_to_si"]


# --------------------------------------------------------------------------- the rule book
@dataclass(frozen=True)
class JointImpedance:
    """Joint-space impedance (SI) of one joint."""

    mass: float        # [kg m^2]
    damping: float     # [N m s/rad]
    stiffness: float   # [N m/rad]


def paper_to_si(md_kg: float, kd_n_per_deg: float, dd_n_s_per_deg: float, radius_m: float) -> JointImpedance:
    """The paper's impedance at the sensor radius -> joint SI (module docstring)."""
    r2 = radius_m * radius_m
    return JointImpedance(md_kg * r2, dd_n_s_per_deg * r2 / DEG, kd_n_per_deg * r2 / DEG)


@dataclass
class RuleBook:
    """Validated rules (the YAML's data) with the look-ups the HMI needs."""

    data: dict
    source: str

    @property
    def version(self) -> int:
        return int(self.data["version"])

    def exercises_for_tone(self, tone: int) -> list[str]:
        return list(self.data["muscle_tone"][int(tone)]["exercises"])

    def movement(self, name: str) -> dict:
        if name not in self.data["movements"]:
            raise ValueError(f"unknown movement {name!r}; movements: {', '.join(self.data['movements'])}")
        return self.data["movements"][name]

    def exercise(self, name: str) -> dict:
        if name not in self.data["exercises"]:
            raise ValueError(f"unknown exercise {name!r}; exercises: {', '.join(EXERCISES)}")
        return self.data["exercises"][name]

    def device_rom_rad(self, joint: str) -> tuple[float, float]:
        lo, hi = self.data["device"]["rom_deg"][joint]
        return lo * DEG, hi * DEG

    def actuator_torque_nm(self, joint: str) -> float:
        a = self.data["device"]["actuators"][joint]
        return a["stall_torque_nm"] * a["gear_ratio"]

    def actuator_speed_rad_s(self, joint: str) -> float:
        a = self.data["device"]["actuators"][joint]
        return a["motor_rpm"] * 6.0 / a["gear_ratio"] * DEG

    def refusal(self, tone: int, exercise: str, movement: str) -> str | None:
        """Why this exercise may not be done (None: it may)."""
        if exercise not in EXERCISES:
            return f"unknown exercise {exercise!r}; exercises: {', '.join(EXERCISES)}"
        if movement not in self.data["movements"]:
            return f"unknown movement {movement!r}; movements: {', '.join(self.data['movements'])}"
        if not 0 <= int(tone) <= 5:
            return f"muscle tone {tone} is not a score 0..5 (Table 1)"
        allowed = self.exercises_for_tone(tone)
        if exercise not in allowed:
            desc = self.data["muscle_tone"][int(tone)]["description"]
            return (f"muscle tone {tone} ({desc}) allows {', '.join(allowed)}, not {exercise} "
                    "(akdogan2011 Table 1)")
        can = self.movement(movement)["exercises"]
        if exercise not in can:
            return (f"the device does not do {exercise} on {movement}: it does {', '.join(can)} there "
                    "(akdogan2011: isometric for the knee only, hip abduction passive only)")
        return None

    def impedance_si(self, movement: str, source: str, level: str | None, radii: dict[str, float]) \
            -> dict[str, JointImpedance]:
        """Joint impedances of a movement: `source` 'teach' or 'level'. Knee:
        one axis on knee_flexion (radius: the calf sensor's). Hip: z on hip_flexion
        (radius: the thigh sensor's), x on knee_flexion (the calf sensor's)."""
        if source == "level":
            if level not in LEVELS:
                raise ValueError(f"unknown resistance level {level!r}; levels: {', '.join(LEVELS)}")
            if movement not in self.data["isotonic_levels"]:
                raise ValueError(f"no isotonic levels for {movement}")
            table = self.data["isotonic_levels"][movement][level]
        else:
            table = self.data["teach_impedance"][movement]
        if movement == "hip_flexion":
            return {"hip_flexion": paper_to_si(**table["z"], radius_m=radii["hip_flexion"]),
                    "knee_flexion": paper_to_si(**table["x"], radius_m=radii["knee_flexion"])}
        return {movement: paper_to_si(**table, radius_m=radii[movement])}

    def safety_limits(self, movement: str) -> dict:
        return dict(self.data["safety"]["limits"][movement])

    def stop_category(self, event: str) -> int:
        return int(self.data["safety"]["events"][event])


def load_rules(path: str | os.PathLike | None = None, text: str | None = None) -> RuleBook:
    """Load and validate a rule file (default: the shipped akdogan2011 rules)."""
    if text is None:
        p = Path(path) if path is not None else default_rules_path()
        try:
            text = p.read_text(encoding="utf-8")
        except OSError as exc:
            raise RuleError(str(p), None, "", f"cannot read the rule file: {exc.strerror}") from exc
        source = str(p)
    else:
        source = str(path or "<text>")
    data, lines = parse_with_lines(text, source)
    validate(data, lines, source)
    return RuleBook(data, source)


def default_rules_path() -> Path:
    """rules/akdogan2011.yaml from the package share, else the source tree."""
    try:
        from ament_index_python.packages import get_package_share_directory

        p = Path(get_package_share_directory("rehab_hmi")) / "rules" / "akdogan2011.yaml"
        if p.is_file():
            return p
    except Exception:  # noqa: BLE001 - not installed: the source tree
        pass
    return Path(__file__).resolve().parents[2] / "rules" / "akdogan2011.yaml"


class RuleStore:
    """The rules in use; a reload that fails keeps the last valid rules."""

    def __init__(self, rules: RuleBook) -> None:
        self.rules = rules
        self.last_error: str | None = None

    def reload(self, path: str | os.PathLike) -> str | None:
        """Load `path`; on failure keep the current rules and return the reason."""
        try:
            self.rules = load_rules(path)
            self.last_error = None
        except RuleError as exc:
            self.last_error = str(exc)
        return self.last_error
