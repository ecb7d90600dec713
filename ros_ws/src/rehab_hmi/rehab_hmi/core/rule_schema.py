"""The schema of the akdogan2011 rule file: its names (joints, exercises,
levels, laws, stop events), the YAML parse that keeps each key's line, and
the validation, one section at a time (schema, units in the key names,
ranges). A bad file raises :class:`RuleError` naming the file, the line and
the reason. :mod:`rehab_hmi.core.rules` loads a file through it and answers
the look-ups.
"""
from __future__ import annotations

import math
from typing import Any

import yaml

from rehab_contracts.topics import FORCE_SENSORS

JOINTS = ("hip_abduction", "hip_flexion", "knee_flexion")
EXERCISES = ("passive", "active", "active_assistive", "isometric", "isotonic", "isokinetic", "teach", "replay",
             "reactive")
LEVELS = ("low", "medium", "high", "very_high")
LAWS = ("pid_gravity", "limb_impedance")
SENSORS = FORCE_SENSORS
STOP_EVENTS = ("emergency_button", "plant_fault", "angle_limit", "speed_limit", "force_limit",
               "taught_force_limit", "sensor_fault")
DEG = math.pi / 180.0


class RuleError(ValueError):
    """A rule file that cannot be used: ``<file>:<line>: <path>: <reason>``."""

    def __init__(self, source: str, line: int | None, path: str, reason: str) -> None:
        self.source, self.line, self.path, self.reason = source, line, path, reason
        where = f"{source}:{line}" if line else source
        super().__init__(f"{where}: {path or '<top>'}: {reason}")


# --------------------------------------------------------------------------- YAML with line numbers
def parse_with_lines(text: str, source: str) -> tuple[Any, dict[tuple, int]]:
    """Parse YAML (safe) and return (data, {key path: 1-based line})."""
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        raise RuleError(source, mark.line + 1 if mark else None, "", f"not valid YAML: {exc}") from exc
    lines: dict[tuple, int] = {}
    loader = yaml.SafeLoader("")

    def build(node, path: tuple) -> Any:
        lines[path] = node.start_mark.line + 1
        if isinstance(node, yaml.MappingNode):
            out = {}
            for k, v in node.value:
                key = loader.construct_object(k, deep=True)
                if key in out:
                    raise RuleError(source, k.start_mark.line + 1, _fmt(path + (key,)), "duplicate key")
                out[key] = build(v, path + (key,))
            return out
        if isinstance(node, yaml.SequenceNode):
            return [build(v, path + (i,)) for i, v in enumerate(node.value)]
        return loader.construct_object(node, deep=True)

    if root is None:
        raise RuleError(source, 1, "", "the rule file is empty")
    return build(root, ()), lines


def _fmt(path: tuple) -> str:
    return ".".join(str(p) for p in path)


class _Checker:
    """Schema checks that know where each value came from."""

    def __init__(self, data: dict, lines: dict[tuple, int], source: str) -> None:
        self.data, self.lines, self.source = data, lines, source

    def fail(self, path: tuple, reason: str):
        line = None
        p = path
        while p and line is None:
            line = self.lines.get(p)
            p = p[:-1]
        raise RuleError(self.source, line or self.lines.get(()), _fmt(path), reason)

    def get(self, path: tuple, kind=dict) -> Any:
        node = self.data
        for i, key in enumerate(path):
            if isinstance(node, list) and isinstance(key, int) and 0 <= key < len(node):
                node = node[key]
                continue
            if not isinstance(node, dict) or key not in node:
                self.fail(path[:i + 1], "missing")
            node = node[key]
        if kind is not None and not isinstance(node, kind) or isinstance(node, bool) and kind is not bool:
            self.fail(path, f"must be a {kind.__name__ if isinstance(kind, type) else kind}, "
                            f"got {type(node).__name__} {node!r}")
        return node

    def number(self, path: tuple, lo: float | None = None, hi: float | None = None, positive: bool = False) -> float:
        v = self.get(path, kind=None)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            self.fail(path, f"must be a finite number, got {v!r}")
        if positive and v <= 0:
            self.fail(path, f"must be > 0, got {v}")
        if lo is not None and v < lo:
            self.fail(path, f"{v} is below the allowed minimum {lo}")
        if hi is not None and v > hi:
            self.fail(path, f"{v} is above the allowed maximum {hi}")
        return float(v)

    def keys(self, path: tuple, allowed, required=()) -> dict:
        d = self.get(path)
        for k in d:
            if k not in allowed:
                self.fail(path + (k,), f"unknown key; allowed: {', '.join(map(str, allowed))}")
        for k in required:
            if k not in d:
                self.fail(path + (k,), "missing")
        return d

    def interval(self, path: tuple, lo: float, hi: float) -> tuple[float, float]:
        v = self.get(path, list)
        if len(v) != 2:
            self.fail(path, f"needs [min, max], got {v!r}")
        a = self.number(path + (0,), lo, hi)
        b = self.number(path + (1,), lo, hi)
        if a >= b:
            self.fail(path, f"min {a} must be below max {b}")
        return a, b


IMP_KEYS = ("md_kg", "kd_n_per_deg", "dd_n_s_per_deg")


def _check_impedance(c: _Checker, path: tuple, movement: str, ranges: dict | None) -> None:
    d = c.keys(path, ("x", "z") if movement == "hip_flexion" else IMP_KEYS,
               ("x", "z") if movement == "hip_flexion" else IMP_KEYS)
    axes = [path + (a,) for a in ("x", "z")] if movement == "hip_flexion" else [path]
    del d
    for ax in axes:
        c.keys(ax, IMP_KEYS, IMP_KEYS)
        for k in IMP_KEYS:
            v = c.number(ax + (k,), 0.0, 1e4)
            if k == "md_kg" and v <= 0:
                c.fail(ax + (k,), "the impedance mass must be > 0")
            if ranges is not None:
                lo, hi = ranges[k]
                if not lo <= v <= hi:
                    c.fail(ax + (k,), f"{v} is outside the paper's explored range [{lo}, {hi}] "
                                      f"(Tables 6-7) for {movement}")


#: the slowest exercise speed the engine plans (slower, a repetition takes longer than a session) [deg/s]
MIN_SPEED_DEG_S = 1.0
TOP_KEYS = ("study", "version", "muscle_tone", "device", "movements", "isotonic_levels", "impedance_ranges",
            "teach_impedance", "exercises", "hold", "rom_wall", "robototherapy", "session", "defaults", "safety")
TOP_REQUIRED = ("study", "version", "muscle_tone", "device", "movements", "isotonic_levels", "exercises", "safety",
                "teach_impedance", "hold", "rom_wall", "robototherapy", "defaults", "impedance_ranges", "session")
PID_KEYS = ("kp_nm_rad", "ki_nm_rad_s", "kv_nm_s_rad")   # the laws' kp, ki, kv
ACTUATOR_KEYS = ("stall_torque_nm", "gear_ratio", "gearbox_nominal_nm", "gearbox_max_nm", "motor_rpm")
# an exercise's optional numbers and their ranges
EXERCISE_NUMBERS = {
    "assist_after_force_n": (0, 1000), "assist_after_move_deg": (0, 90), "force_filter_s": (0, 1),
    "assist_speed_deg_s": (0.1, 360), "end_reached_deg": (0, 30), "load_delay_s": (0, 60), "at_limit_deg": (0, 30),
    "still_deg_s": (0, 100), "load_kg_max": (0, 100), "hold_s": (0.1, 600), "release_s": (0, 60),
    "hold_gain_nm_s_rad": (0, 1e5), "push_cancel": (0, 1), "hold_enter_speed_ratio": (0, 1),
    "hold_leave_speed_ratio": (0, 1), "assist_stiffness_nm_rad": (0, 1e5), "resist_force_n": (0, 1000),
    "resist_after_s": (0, 60), "settle_s": (0, 60),
}
EXERCISE_KEYS = ("law", "description", "pid", "impedance", "limb_gravity", "anchor_tau_s", *EXERCISE_NUMBERS)
# what each exercise's engine (rehab_hmi.core.exercises) needs besides its law's keys
EXERCISE_NEEDS = {
    "passive": ("settle_s",),
    "active_assistive": ("pid", "assist_after_force_n", "assist_after_move_deg", "assist_speed_deg_s",
                         "end_reached_deg"),
    "isometric": ("load_delay_s", "at_limit_deg", "still_deg_s", "load_kg_max", "hold_s", "release_s"),
    "isokinetic": ("hold_gain_nm_s_rad", "push_cancel", "hold_enter_speed_ratio", "hold_leave_speed_ratio"),
    "reactive": ("assist_stiffness_nm_rad", "resist_force_n", "resist_after_s", "pid"),
}
# sections of plain numbers: key -> (min, max); None: must be > 0
TABLES = {
    "hold": {"stiffness_nm_rad": (0, 1e6), "damping_nm_s_rad": (0, 1e6), "inertia_kg_m2": None},
    "rom_wall": {"stiffness_nm_rad": (0, 1e6), "damping_nm_s_rad": (0, 1e6)},
    "robototherapy": {"teaching_weight_band_kg": (0, 1e6), "force_limit_margin": (1.0, 10.0),
                      "replay_start_tolerance_deg": (0, 1e6), "min_taught_force_n": (0, 1e6),
                      "taught_speed_window_s": None},
    "session": {"path_accel_deg_s2": None, "rep_band_deg": (0, 45), "path_settle_s": (0, 10),
                "moving_speed_fraction": (0, 1)},
}
SAFETY_LIMIT_KEYS = ("force_n", "speed_deg_s", "rom_margin_deg")


def validate(data: Any, lines: dict[tuple, int], source: str) -> None:
    """Raise RuleError at the first problem (schema, units, ranges), section by section."""
    if not isinstance(data, dict):
        raise RuleError(source, 1, "", "the rule file must be a mapping")
    c = _Checker(data, lines, source)
    c.keys((), TOP_KEYS, TOP_REQUIRED)
    _check_header(c)
    _check_muscle_tone(c)
    _check_device(c)
    moves = _check_movements(c)
    levels, teach = _check_impedances(c)
    exs = _check_exercises(c)
    _check_tables(c)
    _check_defaults(c, moves)
    _check_safety(c, moves)
    _check_coverage(c, moves, levels, teach, exs)


def _check_header(c: _Checker) -> None:
    if c.get(("study",), str) != "akdogan2011":
        c.fail(("study",), "this rule engine reads akdogan2011 rules")
    if c.get(("version",), int) != 1:
        c.fail(("version",), "unsupported rule file version (this code reads version 1)")


def _check_muscle_tone(c: _Checker) -> None:
    """Table 1: every score 0..5, each with known exercises."""
    tones = c.get(("muscle_tone",))
    if sorted(tones) != list(range(6)):
        c.fail(("muscle_tone",), f"needs the scores 0..5 exactly, got {sorted(tones, key=str)}")
    for s in tones:
        c.keys(("muscle_tone", s), ("description", "exercises"), ("description", "exercises"))
        ex = c.get(("muscle_tone", s, "exercises"), list)
        for i, e in enumerate(ex):
            if e not in EXERCISES:
                c.fail(("muscle_tone", s, "exercises", i), f"unknown exercise {e!r}; exercises: {', '.join(EXERCISES)}")


def _check_device(c: _Checker) -> None:
    """Table 2 (ROM), Tables 3-4 (actuators), the patient mass the device is rated for."""
    c.keys(("device",), ("max_patient_mass_kg", "rom_deg", "limb_rom_deg", "actuators",
                         "mechanism_friction_nm_s_rad"),
           ("max_patient_mass_kg", "rom_deg", "actuators", "mechanism_friction_nm_s_rad"))
    c.number(("device", "max_patient_mass_kg"), 1, 500)
    c.number(("device", "mechanism_friction_nm_s_rad"), 0, 100)
    for section in ("rom_deg", "limb_rom_deg"):
        if section in c.get(("device",)):
            c.keys(("device", section), JOINTS, JOINTS)
            for j in JOINTS:
                c.interval(("device", section, j), -180, 180)
    c.keys(("device", "actuators"), JOINTS, JOINTS)
    for j in JOINTS:
        c.keys(("device", "actuators", j), ACTUATOR_KEYS, ACTUATOR_KEYS)
        for k in ACTUATOR_KEYS:
            c.number(("device", "actuators", j, k), positive=True)
        a = c.get(("device", "actuators", j))
        if a["stall_torque_nm"] * a["gear_ratio"] > a["gearbox_max_nm"]:
            c.fail(("device", "actuators", j), "motor torque x gear ratio exceeds the gearbox's maximum torque")


def _check_movements(c: _Checker) -> dict:
    """The movements (section 4): the joint, its sensor, the held pose, what the device does there."""
    moves = c.keys(("movements",), JOINTS)
    if not moves:
        c.fail(("movements",), "no movement defined")
    rom = c.get(("device", "rom_deg"))
    for m in moves:
        c.keys(("movements", m), ("joint", "sensor", "hold_deg", "exercises"), ("joint", "sensor", "hold_deg",
                                                                                "exercises"))
        if c.get(("movements", m, "joint"), str) != m:
            c.fail(("movements", m, "joint"), f"the {m} movement moves joint {m}")
        if c.get(("movements", m, "sensor"), str) not in SENSORS:
            c.fail(("movements", m, "sensor"), f"sensor must be one of {SENSORS}")
        hold = c.keys(("movements", m, "hold_deg"), JOINTS)
        for j in hold:
            if j == m:
                c.fail(("movements", m, "hold_deg", j), "the moving joint cannot be held")
            c.number(("movements", m, "hold_deg", j), *rom[j])
        for i, e in enumerate(c.get(("movements", m, "exercises"), list)):
            if e not in EXERCISES:
                c.fail(("movements", m, "exercises", i), f"unknown exercise {e!r}")
    return moves


def _check_impedances(c: _Checker) -> tuple[dict, dict]:
    """Tables 6-7's ranges, the section 5.3 levels and the teaching impedance inside them."""
    ranges = c.keys(("impedance_ranges",), ("knee_flexion", "hip_flexion"))
    for m in ranges:
        c.keys(("impedance_ranges", m), IMP_KEYS, IMP_KEYS)
        for k in IMP_KEYS:
            c.interval(("impedance_ranges", m, k), 0, 1e4)
    rng = {m: {k: tuple(ranges[m][k]) for k in IMP_KEYS} for m in ranges}
    levels = c.keys(("isotonic_levels",), ("knee_flexion", "hip_flexion"))
    for m in levels:
        c.keys(("isotonic_levels", m), LEVELS, LEVELS)
        for lv in LEVELS:
            _check_impedance(c, ("isotonic_levels", m, lv), m, rng.get(m))
    teach = c.keys(("teach_impedance",), ("knee_flexion", "hip_flexion"))
    for m in teach:
        _check_impedance(c, ("teach_impedance", m), m, rng.get(m))
    return levels, teach


def _check_exercises(c: _Checker) -> dict:
    """Every exercise's law and what its law and its engine need."""
    exs = c.keys(("exercises",), EXERCISES, EXERCISES)
    for e in exs:
        _check_exercise(c, e)
    for e, needs in EXERCISE_NEEDS.items():
        for k in needs:
            if k not in exs[e]:
                c.fail(("exercises", e, k), f"missing ({e} needs it)")
    iso = exs["isokinetic"]
    if iso["hold_leave_speed_ratio"] > iso["hold_enter_speed_ratio"]:
        c.fail(("exercises", "isokinetic", "hold_leave_speed_ratio"),
               "must not be above hold_enter_speed_ratio (the holding phase would flicker)")
    return exs


def _check_exercise(c: _Checker, e: str) -> None:
    d = c.keys(("exercises", e), EXERCISE_KEYS, ("law",))
    law = c.get(("exercises", e, "law"), str)
    if law not in LAWS:
        c.fail(("exercises", e, "law"), f"unknown law {law!r}; the rules may use {', '.join(LAWS)}")
    if law == "pid_gravity" and "pid" not in d:
        c.fail(("exercises", e), "a pid_gravity exercise needs pid gains")
    if law == "limb_impedance":
        for k in ("impedance", "limb_gravity", "anchor_tau_s"):
            if k not in d:
                c.fail(("exercises", e, k), "missing (limb_impedance exercises need it)")
        if d["impedance"] not in ("teach", "level"):
            c.fail(("exercises", e, "impedance"), "must be 'teach' or 'level'")
        c.number(("exercises", e, "limb_gravity"), 0, 1)
        c.number(("exercises", e, "anchor_tau_s"), 1e-3, 10)
    if "pid" in d:
        c.keys(("exercises", e, "pid"), PID_KEYS, PID_KEYS)
        for k in PID_KEYS:
            c.number(("exercises", e, "pid", k), 0, 1e6)
    for k, (lo, hi) in EXERCISE_NUMBERS.items():
        if k in d:
            c.number(("exercises", e, k), lo, hi)


def _check_tables(c: _Checker) -> None:
    """The sections of plain numbers: hold, rom_wall, robototherapy, session."""
    for sec, table in TABLES.items():
        c.keys((sec,), tuple(table), tuple(table))
        for k in table:
            c.number((sec, k), 0, 1e6)
    for sec, table in TABLES.items():
        for k, bounds in table.items():
            if bounds is None:
                c.number((sec, k), positive=True)
            elif bounds != (0, 1e6):
                c.number((sec, k), *bounds)


def _check_defaults(c: _Checker, moves: dict) -> None:
    c.keys(("defaults",), ("speed_deg_s", "repetitions", "rom_deg"), ("speed_deg_s", "repetitions", "rom_deg"))
    rom = c.get(("device", "rom_deg"))
    for m in moves:
        c.number(("defaults", "speed_deg_s", m), MIN_SPEED_DEG_S, 360)
        a, b = (c.number(("defaults", "rom_deg", m, i), *rom[m]) for i in (0, 1))
        if a == b:
            c.fail(("defaults", "rom_deg", m), "the ROM's two angles must differ")
    c.number(("defaults", "repetitions"), 1, 1000)


def _check_safety(c: _Checker, moves: dict) -> None:
    """The supervisor's limits per movement and the stop category of every event."""
    keys = ("limits", "events", "stop_ramp_s", "stop_settle_s", "reinit_settle_s")
    c.keys(("safety",), keys, keys)
    for k in ("stop_ramp_s", "stop_settle_s", "reinit_settle_s"):
        c.number(("safety", k), 0.0, 5.0)
    for m in moves:
        c.keys(("safety", "limits", m), SAFETY_LIMIT_KEYS, SAFETY_LIMIT_KEYS)
        c.number(("safety", "limits", m, "force_n"), positive=True, hi=2000)
        c.number(("safety", "limits", m, "speed_deg_s"), positive=True, hi=360)
        c.number(("safety", "limits", m, "rom_margin_deg"), 0, 45)
    c.keys(("safety", "events"), STOP_EVENTS, STOP_EVENTS)
    for ev in STOP_EVENTS:
        v = c.get(("safety", "events", ev), int)
        if v not in (0, 1, 2):
            c.fail(("safety", "events", ev), f"stop category must be 0, 1 or 2, got {v}")


def _check_coverage(c: _Checker, moves: dict, levels: dict, teach: dict, exs: dict) -> None:
    """The exercises every movement names must have rules."""
    for m in moves:
        for e in c.get(("movements", m, "exercises"), list):
            if e == "isotonic" and m not in levels:
                c.fail(("movements", m, "exercises"), f"isotonic on {m} needs isotonic_levels.{m}")
            if exs[e]["law"] == "limb_impedance" and m not in teach:
                c.fail(("movements", m, "exercises"), f"{e} on {m} needs teach_impedance.{m}")
