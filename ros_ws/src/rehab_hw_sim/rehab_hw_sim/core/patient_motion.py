"""Simulated patients of akdogan2011's exercises: the joint torque their
muscles put on their own limb, from what they intend to do.

A patient intends a motion of one joint (an LSPB through the ROM at a speed,
with dwells and repetitions: the :class:`~rehab_hw_sim.core.limb_motion.MotionConfig`
the therapist's hand has too) and drives the limb toward it like a muscle
servo: a PD (and, holding still, an integral: an isometric contraction adapts
to the load) plus the share ``gravity_support`` of the limb's own weight they
carry (1 for a healthy subject moving against gravity; 0 when the robot
carries the limb or the patient cannot), saturated at their strength.

Behaviours:

- ``move``: through the ROM at the set speed, ``repetitions`` times
  (isotonic, isokinetic, active);
- ``push``: pushes with a constant effort ``push_nm`` toward the ROM's far
  end, then back to the start, ``repetitions`` times, whatever the speed
  (a patient trying to go faster than an isokinetic robot lets them);
- ``hold``: to the ROM's end at the set speed, then hold there (isometric);
- ``reach``: toward the ROM's end, but only as far as ``reach_deg``; there the
  patient can go no further and relaxes by ``release_nm`` (active assistive);
- ``resist``: relaxed, then from ``resist_onset_s`` resists any motion with a
  stiffness that grows over ``resist_ramp_s`` to ``resist_stiffness_nm_rad``
  (a spasm), or with ``resist_direction`` +1/-1 only being moved further that
  way (a patient resisting the therapy's motion): robototherapy's force limit;
- ``relaxed``: no muscle torque at all (passive, a patient taught by the PT).

The numbers are not the paper's (it tested healthy subjects and gives none):
they are defaults of ours, each a field.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from rehab_contracts.limb_split import split_model
from rehab_contracts.robot_model import RobotModel
from rehab_hw_sim.core.limb_motion import DEG, MotionConfig

BEHAVIOURS = ("move", "push", "hold", "reach", "resist", "relaxed")


@dataclass
class PatientConfig(MotionConfig):
    """The patient's intended motion and muscle servo (:class:`MotionConfig`) and their behaviour."""

    who = "patient"
    behaviour: str = "relaxed"
    ki_nm_rad_s: float = 0.0          # hold: 3000 (an isometric contraction removes its error)
    gravity_support: float = 1.0
    reach_deg: float | None = None
    release_nm: float = 1.0
    resist_onset_s: float = 1.0
    resist_ramp_s: float = 1.0
    resist_stiffness_nm_rad: float = 300.0
    resist_damping_nm_s_rad: float = 10.0
    resist_direction: float = 0.0     # 0: resists any displacement (a spasm); +1/-1: only beyond the onset
                                      # position in that direction (resists being driven further)
    push_nm: float = 20.0

    def validate(self, who: str | None = None) -> None:
        who = who or self.who
        if self.behaviour not in BEHAVIOURS:
            raise ValueError(f"{who} behaviour must be one of {BEHAVIOURS}, got {self.behaviour!r}")
        super().validate(who)
        if not 0.0 <= self.gravity_support <= 1.5:
            raise ValueError(f"{who} gravity_support must be in [0, 1.5]")


@dataclass
class PatientMotion:
    """The patient's muscle torque on the limb (joint space, N m)."""

    model: RobotModel
    config: PatientConfig = field(default_factory=PatientConfig)

    def __post_init__(self) -> None:
        c = self.config
        c.validate()
        if c.joint not in self.model.joint_names:
            raise ValueError(f"patient joint {c.joint!r} is not one of {self.model.joint_names}")
        self.j = self.model.joint_names.index(c.joint)
        self.robot, self.limb, self.has_limb = split_model(self.model)
        a, b = c.rom_rad
        if c.behaviour == "move":
            pts = c.there_and_back()
        elif c.behaviour == "hold":
            pts = [a, b]
        elif c.behaviour == "reach":
            r = (c.reach_deg if c.reach_deg is not None else c.rom_deg[1]) * DEG
            pts = [a, r]
        else:
            pts = [a, a]
        self.path = c.path(pts)
        self.integral = 0.0
        self.push_leg = 0                 # push: 0 toward the far end, 1 back, ...
        self.anchor: float | None = None
        self.last_t = None

    def intent(self, t: float) -> tuple[float, float, float]:
        return self.path.sample(t)

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        c = self.config
        tau = np.zeros(self.model.nq)
        if c.behaviour == "relaxed":
            return tau
        g = self.limb.gravity(q) if self.has_limb else np.zeros(self.model.nq)
        j = self.j
        dt = 0.0 if self.last_t is None else max(0.0, t - self.last_t)
        self.last_t = t
        if c.behaviour == "resist":
            if t < c.resist_onset_s:
                return tau
            if self.anchor is None:
                self.anchor = float(q[j])
            k = c.resist_stiffness_nm_rad * min(1.0, (t - c.resist_onset_s) / max(c.resist_ramp_s, 1e-9))
            dx = q[j] - self.anchor
            if c.resist_direction and dx * c.resist_direction < 0:
                return tau
            tau[j] = -k * dx - c.resist_damping_nm_s_rad * v[j]
            tau[j] = float(np.clip(tau[j], -c.max_torque_nm, c.max_torque_nm))
            return tau
        if c.behaviour == "push":
            if t < c.start_s or self.push_leg >= 2 * c.repetitions:
                tau[j] = c.gravity_support * g[j]
                return tau
            a, b = c.rom_rad
            target = b if self.push_leg % 2 == 0 else a
            sgn = math.copysign(1.0, target - (a if self.push_leg % 2 == 0 else b))
            if (target - q[j]) * sgn <= 1.0 * DEG:
                self.push_leg += 1
            tau[j] = float(np.clip(c.gravity_support * g[j] + sgn * c.push_nm, -c.max_torque_nm, c.max_torque_nm))
            return tau
        qi, vi, _ = self.intent(t)
        done = t >= self.path.t_end
        e = qi - q[j]
        if c.behaviour == "reach" and done:
            # can go no further: the effort is gone, the limb sags back by release_nm
            tau[j] = c.gravity_support * g[j] - c.release_nm * math.copysign(1.0, self.path.points[-1]
                                                                             - self.path.points[0])
            return tau
        if c.ki_nm_rad_s > 0 and (c.behaviour == "hold" and done):
            self.integral = float(np.clip(self.integral + e * dt, -1.0, 1.0))
        u = c.gravity_support * g[j] + c.kp_nm_rad * e + c.kd_nm_s_rad * (vi - v[j]) + c.ki_nm_rad_s * self.integral
        tau[j] = float(np.clip(u, -c.max_torque_nm, c.max_torque_nm))
        return tau
