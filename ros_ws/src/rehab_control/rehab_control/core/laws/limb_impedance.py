"""Impedance control of Physiotherobot with the patient's limb in the braces
(akdogan2011 section 5: "except in the passive (ROM) exercises, impedance
control has been employed in all exercise types").

Hogan's law in Yoshikawa's joint-space form (as :mod:`impedance`), on the
robot-only model (the mechanism the controller knows), with the patient's
interaction torque τ_ext = Σ Jᵀ F (F: the force the limb applies on the
sensors, so a push makes the robot yield in its direction):

    f  = g_F · LPF(τ_ext) + s · G_limb(q) + f_load + f_wall + f_iso
    a  = Md⁻¹ [Dd (q̇d − q̇) + Kd (qd − q) + f] + q̈d
    τ  = M_r(q) a + h_r(q, q̇) − LPF(τ_ext) + c_f q̇

With the robot's own body M_r q̈ + h_r = τ + τ_ext this makes the robot move
as Md ë + Dd ė + Kd e = f: the exercise's impedance against the patient.

- ``li_limb_gravity`` s (rules: ``limb_gravity``): 1 = the robot also carries
  the limb's weight (from the patient's data) on the exercise joint, 0 = only
  the mechanism's (isometric, active, isokinetic). Held joints always carry it.
- ``li_load_torque``: a constant torque the robot puts on the limb on the
  exercise joint (isometric: τ = F_g l_calf, eqs. 15-16).
- ``li_rom_min``/``li_rom_max`` with ``li_wall_stiffness``/``li_wall_damping``:
  a one-sided wall at the therapist's ROM on the exercise joint: the limb
  never goes past it.
- ``li_iso_speed``, ``li_iso_gain``, ``li_iso_cancel``: isokinetic (section
  5.4): above the set speed the sensed push along the motion is cancelled
  (share ``li_iso_cancel``: "an equivalent counter-resistance force ... by
  calculating the force value detected by the force sensor") and the excess
  speed resisted, so the speed stays at the set value.
- ``li_force_filter_s``: first-order filter of the sensed torque. The sensed
  force carries the limb's inertia one period late; without a filter the
  loop is unstable whenever the limb's inertia exceeds Md (hip: 3 kg m² vs
  Md 0.7 kg m²); 10 ms makes it stable (tested).
- ``li_friction_comp`` c_f: the mechanism's viscous friction, compensated.
- ``li_joint``: the exercise joint. Only that joint is in impedance (its own
  row, the others assumed still); the other joints are held by a stiff PD
  (their impedance stiffness and damping) with the whole leg's gravity. The
  controller senses one force sensor (the movement's: calf for the knee, thigh
  for the hip): that sensor carries the exercise joint's whole row for the
  knee; for the hip the calf's moment about the hip is not sensed (a second
  wrench input of the controller would remove that limitation; meanwhile
  ``li_calf_estimate`` = 1 adds the calf's share estimated from the limb
  model for a still, relaxed calf, which is what a held knee has).
  ``li_joint`` = -1: every joint in impedance (the coupled law above).

Units are SI; the paper's Md kg, Kd N/°, Dd N s/° at the sensor radius are
converted by the HMI (rehab_hmi.core.rules).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rehab_contracts.limb_split import split_model
from rehab_contracts.params import setting
from rehab_contracts.robot_model import RobotModel
from rehab_control.core.laws.base import LawBase, LawInput, gain_vector
from rehab_control.core.laws.gains import ImpedanceGains


@dataclass(frozen=True)
class LimbImpedanceSettings(ImpedanceGains):
    """The impedance and akdogan2011's exercise-mode terms (rehab_hmi's rules set them per exercise)."""

    li_joint: float = setting(-1.0, "limb_impedance: index of the exercise joint (-1 = none)", -1.0, 100.0)
    li_limb_gravity: float = setting(0.0, "limb_impedance: share of the limb's weight the robot carries on the "
                                     "exercise joint (rules: limb_gravity)", 0.0, 1.0)
    li_friction_comp: float = setting(0.0, "limb_impedance: viscous friction compensated [N m s/rad]", 0.0, 1e4)
    li_load_torque: float = setting(0.0, "limb_impedance: constant torque on the limb, exercise joint [N m] "
                                    "(isometric: F_g l_calf)", -1e4, 1e4)
    li_rom_min: float = setting(-1000.0, "limb_impedance: ROM wall, lower [rad]", -1e3, 1e3)
    li_rom_max: float = setting(1000.0, "limb_impedance: ROM wall, upper [rad]", -1e3, 1e3)
    li_wall_stiffness: float = setting(0.0, "limb_impedance: ROM wall stiffness [N m/rad]", 0.0, 1e7)
    li_wall_damping: float = setting(0.0, "limb_impedance: ROM wall damping [N m s/rad]", 0.0, 1e6)
    li_iso_speed: float = setting(0.0, "limb_impedance: isokinetic set speed [rad/s] (0 = off)", 0.0, 100.0)
    li_iso_gain: float = setting(400.0, "limb_impedance: isokinetic resistance per rad/s above the set speed "
                                 "[N m s/rad]", 0.0, 1e6)
    li_force_filter_s: float = setting(0.01, "limb_impedance: time constant of the sensed-torque filter [s]",
                                       0.0, 1.0)
    li_force_gain: float = setting(1.0, "limb_impedance: gain on the sensed torque in the impedance", 0.0, 10.0)
    li_iso_cancel: float = setting(1.0, "limb_impedance: share of the sensed push cancelled above the isokinetic "
                                   "speed", 0.0, 1.0)
    li_calf_estimate: float = setting(0.0, "limb_impedance: 1 = add the unsensed calf sensor's share from the "
                                      "limb model (hip exercises sense the thigh only)", 0.0, 1.0)


class LimbImpedanceLaw(LawBase):
    name = "limb_impedance"
    Settings = LimbImpedanceSettings

    uses_force = True

    def __init__(self, model: RobotModel, settings: LimbImpedanceSettings | None = None) -> None:
        s = settings or LimbImpedanceSettings()
        self.settings = s
        joint, limb_gravity, friction_comp, load_torque = s.li_joint, s.li_limb_gravity, s.li_friction_comp, \
            s.li_load_torque
        rom_min, rom_max, wall_stiffness, wall_damping = s.li_rom_min, s.li_rom_max, s.li_wall_stiffness, \
            s.li_wall_damping
        iso_speed, iso_gain, force_filter_s, force_gain = s.li_iso_speed, s.li_iso_gain, s.li_force_filter_s, \
            s.li_force_gain
        calf_estimate, iso_cancel = s.li_calf_estimate, s.li_iso_cancel
        self.model = model
        n = model.nq
        self.md = gain_vector(s.impedance_mass, n, "impedance_mass")
        if np.any(self.md <= 0):
            raise ValueError("impedance_mass must be positive")
        self.dd = gain_vector(s.impedance_damping, n, "impedance_damping")
        self.stiffness = gain_vector(s.impedance_stiffness, n, "impedance_stiffness")
        self.robot, self.limb, self.has_limb = split_model(model)
        self.joint = int(round(joint))
        if not -1 <= self.joint < n:
            raise ValueError(f"li_joint {joint} is not a joint index of this {n}-joint robot (or -1)")
        for nm, v in (("li_limb_gravity", limb_gravity), ("li_friction_comp", friction_comp),
                      ("li_wall_stiffness", wall_stiffness), ("li_wall_damping", wall_damping),
                      ("li_iso_speed", iso_speed), ("li_iso_gain", iso_gain), ("li_force_filter_s", force_filter_s),
                      ("li_force_gain", force_gain)):
            if not math.isfinite(v) or v < 0:
                raise ValueError(f"{nm} must be finite and >= 0, got {v}")
        if rom_min >= rom_max:
            raise ValueError(f"li_rom_min {rom_min} must be below li_rom_max {rom_max}")
        self.s = float(limb_gravity)
        self.cf = float(friction_comp)
        self.load = float(load_torque)
        self.rom = (float(rom_min), float(rom_max))
        self.wall = (float(wall_stiffness), float(wall_damping))
        self.iso = (float(iso_speed), float(iso_gain))
        self.tf = float(force_filter_s)
        self.gf = float(force_gain)
        self.calf_estimate = float(calf_estimate) > 0.5
        self.iso_cancel = float(iso_cancel)
        if self.calf_estimate and ("knee_flexion" not in model.joint_names or not model.model.existFrame("calf_sensor")):
            raise ValueError("li_calf_estimate needs a knee_flexion joint and a calf_sensor frame")
        self.filtered: np.ndarray | None = None

    def compute(self, x: LawInput) -> np.ndarray:
        n = self.model.nq
        raw = np.zeros(n) if x.tau_ext is None else np.asarray(x.tau_ext, dtype=float)
        if self.calf_estimate and self.has_limb:
            raw = raw + self.unsensed_calf(x.q)
        if self.filtered is None or self.tf <= 0:
            self.filtered = raw.copy()
        else:
            self.filtered = self.filtered + (x.dt / (self.tf + x.dt)) * (raw - self.filtered)
        tau_ext = self.filtered
        f = self.gf * tau_ext
        if self.has_limb:
            g = self.limb.gravity(x.q)
            if self.joint >= 0:
                g[self.joint] *= self.s
            f = f + g
        j = self.joint
        if j >= 0:
            f[j] += self.load
            lo, hi = self.rom
            k, d = self.wall
            if x.q[j] > hi:
                f[j] += -k * (x.q[j] - hi) - d * max(x.v[j], 0.0)
            elif x.q[j] < lo:
                f[j] += -k * (x.q[j] - lo) - d * min(x.v[j], 0.0)
            vset, gain = self.iso
            if vset > 0:
                speed = abs(x.v[j])
                band = 0.02  # rad/s: the cancellation blends in just below the set speed
                w = min(1.0, max(0.0, (speed - (vset - band)) / band))
                if w > 0:
                    sgn = math.copysign(1.0, x.v[j])
                    push = max(0.0, sgn * f[j])
                    f[j] -= self.iso_cancel * w * sgn * push + sgn * gain * max(0.0, speed - vset)
        a = (self.dd * (x.vd - x.v) + self.stiffness * (x.qd - x.q) + f) / self.md + x.ad
        if j < 0:
            return self.robot.mass_matrix(x.q) @ a + self.robot.nonlinear_effects(x.q, x.v) - tau_ext + self.cf * x.v
        # One exercise joint in impedance; the others held by a stiff PD with the whole leg's gravity
        # (robot and limb): the controller senses one sensor, so a coupled multi-joint impedance would
        # act on a partial interaction torque (see the module docstring).
        nle = self.robot.nonlinear_effects(x.q, x.v)
        tau = self.stiffness * (x.qd - x.q) + self.dd * (x.vd - x.v) + self.model.gravity(x.q) + self.cf * x.v
        tau[j] = self.robot.mass_matrix(x.q)[j, j] * a[j] + nle[j] - tau_ext[j] + self.cf * x.v[j]
        return tau

    def unsensed_calf(self, q: np.ndarray) -> np.ndarray:
        """Hip exercises sense the thigh only: the calf sensor's share, estimated from the
        limb model for a still calf and no knee muscle torque (the knee is held): the calf
        carries -G_limb,knee perpendicular to the calf (rehab_hw_sim.core.limb_sensors' split)."""
        k = self.model.joint_names.index("knee_flexion")
        jc = self.model.frame_jacobian(q, "calf_sensor")[:3]
        col = jc[:, k]
        f2 = col * (-self.limb.gravity(q)[k] / float(col @ col))
        out = jc.T @ f2
        out[k] = 0.0
        return out

    def reset(self) -> None:
        self.filtered = None
