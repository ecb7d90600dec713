"""From the therapist's choice to what the robot is told (akdogan2011 section
3.2: "According to the exercise type, the central interface unit determines
impedance control parameters using rules and the database").

:func:`plan_exercise` checks the request against the rules and the patient
(Table 1's muscle tone, what the device can do, the device's ROM, the
speed and load limits) and refuses it with a clear reason, or returns an
:class:`ExerciseSpec`: the joint, the held pose, the ROM, speed,
repetitions, load, the sensor radii and the controller modes (law, gains,
impedance in SI) the exercise uses. Angles: degrees at the edge (``*_deg``),
radians inside.

Knee angles are the robot's ``knee_flexion`` joint (relative to the thigh,
flexion positive); the therapist's ROM ``[A, B]`` is ordered: the exercise
starts at A, B is the far end (the paper's "extension limit" where the
isometric load is applied, and the end active assistive completes).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from rehab_hmi.core.profile import Profile
from rehab_hmi.core.rules import DEG, JOINTS, LEVELS, MIN_SPEED_DEG_S, RuleBook

G = 9.81  # akdogan2011 eq. 15 with g = 9.81 (docs/papers.md)


class Refusal(ValueError):
    """The exercise may not be done: the message is the reason."""


@dataclass(frozen=True)
class ExerciseRequest:
    exercise: str
    movement: str = "knee_flexion"
    level: str = ""
    rom_deg: tuple[float, ...] = ()
    speed_deg_s: float = 0.0
    repetitions: int = 0
    load_kg: float = 0.0
    duration_s: float = 0.0      # teach / active: how long the session watches (0 = by repetitions)


@dataclass
class ModeSpec:
    """What the controller is told (rehab_msgs/ControlMode)."""

    exercise: str
    law: str
    kp: list[float] = field(default_factory=list)
    ki: list[float] = field(default_factory=list)
    kv: list[float] = field(default_factory=list)
    impedance_mass: list[float] = field(default_factory=list)
    impedance_damping: list[float] = field(default_factory=list)
    impedance_stiffness: list[float] = field(default_factory=list)
    params: dict[str, float] = field(default_factory=dict)
    phase: str = ""

    def changes(self) -> dict:
        """The controller core's parameter changes (ControllerCore.select)."""
        out: dict = dict(self.params)
        for key, vals in (("kp", self.kp), ("ki", self.ki), ("kv", self.kv), ("impedance_mass", self.impedance_mass),
                          ("impedance_damping", self.impedance_damping),
                          ("impedance_stiffness", self.impedance_stiffness)):
            if vals:
                out[key] = list(vals)
        return out


@dataclass
class ExerciseSpec:
    request: ExerciseRequest
    profile: Profile
    joint: str
    j: int                              # index in JOINTS
    sensor: str                         # thigh | calf
    radius_m: float                     # of the exercise joint's sensor
    radii: dict[str, float]
    hold_rad: dict[str, float]
    rom: tuple[float, float]            # start, far end [rad]
    speed: float                        # [rad/s]
    repetitions: int
    load_kg: float
    load_torque_nm: float               # isometric: F_g l_calf toward the start
    load_force_n: float                 # isometric: F_g = m g sin(theta2)
    force_limit_n: float
    speed_limit: float                  # [rad/s]
    rom_margin: float                   # [rad]
    rules: RuleBook = field(repr=False, default=None)

    @property
    def exercise(self) -> str:
        return self.request.exercise

    @property
    def movement(self) -> str:
        return self.request.movement

    @property
    def direction(self) -> float:
        """+1 when the far end is above the start."""
        return 1.0 if self.rom[1] > self.rom[0] else -1.0

    def start_pose(self) -> list[float]:
        q = [self.hold_rad.get(jn, 0.0) for jn in JOINTS]
        q[self.j] = self.rom[0]
        return q

    def parameters(self) -> dict:
        """For the session record."""
        r = self.request
        return {"exercise": r.exercise, "movement": r.movement, "level": r.level,
                "rom_deg": [math.degrees(a) for a in self.rom], "speed_deg_s": math.degrees(self.speed),
                "repetitions": self.repetitions, "load_kg": self.load_kg, "load_force_n": self.load_force_n,
                "force_limit_n": self.force_limit_n, "rules_version": self.rules.version if self.rules else None}

    # ------------------------------------------------------------------ modes
    def pid_mode(self, phase: str, gains_from: str | None = None) -> ModeSpec:
        pid = self.rules.exercise(gains_from or self.exercise).get("pid") or self.rules.exercise("passive")["pid"]
        n = len(JOINTS)
        return ModeSpec(self.exercise, "pid_gravity", [pid["kp_nm_rad"]] * n, [pid["ki_nm_rad_s"]] * n,
                        [pid["kv_nm_s_rad"]] * n, phase=phase)

    def impedance_mode(self, phase: str, *, level_impedance: bool = False, load: bool = False, iso: bool = False,
                       stiffness_override: float | None = None) -> ModeSpec:
        """limb_impedance for the exercise joint, the held joints stiff."""
        rules = self.rules
        ex = rules.exercise(self.exercise)
        source = "level" if level_impedance else "teach"
        imp = rules.impedance_si(self.movement if self.movement != "hip_abduction" else "hip_flexion", source,
                                 self.request.level or None, self.radii)
        hold = rules.data["hold"]
        md, dd, stiffness = [], [], []
        for jn in JOINTS:
            if jn == self.joint and jn in imp:
                md.append(imp[jn].mass)
                dd.append(imp[jn].damping)
                stiffness.append(imp[jn].stiffness)
            else:
                # held joints (the hip rules' x axis, Link 2, is the knee: held at its pose here, so
                # the rules' x values are not used; see rehab_control limb_impedance)
                md.append(hold["inertia_kg_m2"])
                dd.append(hold["damping_nm_s_rad"])
                stiffness.append(hold["stiffness_nm_rad"])
        if stiffness_override is not None:
            stiffness[self.j] = stiffness_override
        wall = rules.data["rom_wall"]
        lo, hi = sorted(self.rom)
        params = {
            "li_joint": float(self.j), "li_limb_gravity": float(ex.get("limb_gravity", 0.0)),
            "li_friction_comp": float(rules.data["device"]["mechanism_friction_nm_s_rad"]),
            "li_load_torque": float(self.load_torque_nm if load else 0.0),
            "li_rom_min": lo, "li_rom_max": hi,
            "li_wall_stiffness": float(wall["stiffness_nm_rad"]), "li_wall_damping": float(wall["damping_nm_s_rad"]),
            "li_iso_speed": float(self.speed if iso else 0.0),
            "li_iso_gain": float(ex.get("hold_gain_nm_s_rad", 400.0)),
            "li_iso_cancel": float(ex.get("push_cancel", 1.0)),
            "li_force_filter_s": 0.01, "li_force_gain": 1.0,
            "li_calf_estimate": 1.0 if self.sensor == "thigh" else 0.0,
        }
        return ModeSpec(self.exercise, "limb_impedance", impedance_mass=md, impedance_damping=dd,
                        impedance_stiffness=stiffness, params=params, phase=phase)


def plan_exercise(rules: RuleBook, profile: Profile, req: ExerciseRequest) -> ExerciseSpec:
    """Check the request and build its spec, or raise Refusal with the reason."""
    reason = rules.refusal(profile.muscle_tone, req.exercise, req.movement)
    if reason:
        raise Refusal(reason)
    if profile.mass_kg > rules.data["device"]["max_patient_mass_kg"]:
        raise Refusal(f"patient weight {profile.mass_kg:g} kg is above the device's "
                      f"{rules.data['device']['max_patient_mass_kg']} kg")
    mv = rules.movement(req.movement)
    joint = mv["joint"]
    lo_dev, hi_dev = rules.data["device"]["rom_deg"][joint]
    rom = tuple(req.rom_deg) if req.rom_deg else tuple(rules.data["defaults"]["rom_deg"][req.movement])
    if len(rom) != 2 or not all(math.isfinite(a) for a in rom):
        raise Refusal(f"the ROM needs two finite angles A B [deg], got {list(req.rom_deg)}")
    if rom[0] == rom[1]:
        raise Refusal("the ROM's two angles must differ")
    for a in rom:
        if not lo_dev <= a <= hi_dev:
            raise Refusal(f"ROM angle {a:g} deg is outside the device's {joint} range {lo_dev:g}..{hi_dev:g} deg "
                          "(akdogan2011 Table 2)")
    limits = rules.safety_limits(req.movement)
    speed = req.speed_deg_s or rules.data["defaults"]["speed_deg_s"][req.movement]
    if not math.isfinite(speed) or speed < MIN_SPEED_DEG_S:
        raise Refusal(f"speed must be at least {MIN_SPEED_DEG_S:g} deg/s, got {speed:g} deg/s")
    if speed > limits["speed_deg_s"]:
        raise Refusal(f"speed {speed:g} deg/s is above the safety limit {limits['speed_deg_s']:g} deg/s for "
                      f"{req.movement}")
    reps = req.repetitions or rules.data["defaults"]["repetitions"]
    if reps < 1 or reps > 1000:
        raise Refusal(f"repetitions must be 1..1000, got {reps}")
    if req.exercise == "isotonic" and req.level not in LEVELS:
        raise Refusal(f"isotonic needs a resistance level: {', '.join(LEVELS)} (got {req.level or 'none'!r})")
    load_kg, load_force, load_torque = 0.0, 0.0, 0.0
    if req.exercise == "isometric":
        lmax = rules.exercise("isometric")["load_kg_max"]
        if not 0 < req.load_kg <= lmax:
            raise Refusal(f"isometric needs a load 0 < m <= {lmax:g} kg (got {req.load_kg:g})")
        load_kg = req.load_kg
        theta2 = rom[1] * DEG                        # the knee angle at the limit (eq. 15's theta2)
        load_force = load_kg * G * math.sin(theta2)  # eq. 15
        load_torque = -math.copysign(1.0, rom[1] - rom[0]) * load_force * profile.calf_m   # eq. 16, toward the start
        if abs(load_torque) > rules.actuator_torque_nm(joint):
            raise Refusal(f"the load needs {abs(load_torque):.1f} N m, above the knee actuator's "
                          f"{rules.actuator_torque_nm(joint):g} N m")
    elif req.load_kg:
        raise Refusal(f"--load is for isometric exercises, not {req.exercise}")
    hold = {jn: a * DEG for jn, a in mv["hold_deg"].items()}
    radii = {"knee_flexion": profile.calf_m, "hip_flexion": 0.6 * profile.thigh_m, "hip_abduction": 0.6 * profile.thigh_m}
    return ExerciseSpec(
        request=req, profile=profile, joint=joint, j=JOINTS.index(joint), sensor=mv["sensor"],
        radius_m=radii[joint], radii=radii, hold_rad=hold, rom=(rom[0] * DEG, rom[1] * DEG), speed=speed * DEG,
        repetitions=int(reps), load_kg=load_kg, load_torque_nm=load_torque, load_force_n=load_force,
        force_limit_n=float(limits["force_n"]), speed_limit=float(limits["speed_deg_s"]) * DEG,
        rom_margin=float(limits["rom_margin_deg"]) * DEG, rules=rules)
