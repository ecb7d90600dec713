"""Every law parameter with its default (the papers' where they give one),
meaning and range: plain data, turned into ROS parameters by the controller
node and used as they are by the in-process runner."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class LawParam:
    name: str
    default: Any
    description: str
    min: float | None = None
    max: float | None = None


LAW_PARAMETERS: list[LawParam] = [
    LawParam("kp", [16.0], "proportional gain per joint (one value: all joints) (zhang2011: 16; pan2013 PID: 300)",
             0.0, 1e7),
    LawParam("kv", [8.0], "derivative gain per joint (zhang2011: 8; pan2013 PID: 1.5)", 0.0, 1e6),
    LawParam("ki", [0.5], "integral gain per joint (pan2013: 0.5)", 0.0, 1e7),
    LawParam("integral_limit", [1.0], "PID anti-windup: |∫e dt| <= this [rad s]", 0.0, 1e3),
    LawParam("rbf_centers", [-4.0, -2.0, 0.0, 2.0], "zhang2011 RBF centres c_j (each [c_j]*2n)", -1e3, 1e3),
    LawParam("rbf_width", 5.0, "zhang2011 RBF width b_j", 1e-6, 1e6),
    LawParam("rbf_gamma", 100.0, "zhang2011 adaptation gain gamma", 0.0, 1e9),
    LawParam("rbf_k1", 0.001, "zhang2011 leakage k1", 0.0, 1e3),
    LawParam("rbf_q", 60.0, "zhang2011 Lyapunov Q = q I", 1e-9, 1e9),
    LawParam("rbf_weight_bound", 1000.0, "bound on every RBF weight (on top of the k1 leakage)", 1e-9, 1e12),
    LawParam("impedance_mass", [1.0], "impedance/admittance Md per joint [kg m^2]", 1e-6, 1e6),
    LawParam("impedance_damping", [20.0], "impedance/admittance Dd per joint [N m s/rad]", 0.0, 1e7),
    LawParam("impedance_stiffness", [100.0], "impedance/admittance Kd per joint [N m/rad]", 0.0, 1e8),
    LawParam("sl_lambda", [10.0], "Slotine-Li Λ per joint [1/s] (pehlivan2013: not given)", 0.0, 1e4),
    LawParam("sl_kd", [1.0], "Slotine-Li K_D per joint [N m s/rad] (pehlivan2013: not given)", 0.0, 1e6),
    LawParam("sl_gamma_a", 0.1, "Slotine-Li Γ⁻¹ of the inertia-like block I_a", 0.0, 1e9),
    LawParam("sl_gamma_v", 0.1, "Slotine-Li Γ⁻¹ of the velocity-like block I_v", 0.0, 1e9),
    LawParam("sl_gamma_rbf", 5.0, "Slotine-Li Γ⁻¹ of the patient RBF block", 0.0, 1e9),
    LawParam("sl_rbf_count", 80, "Gaussian RBFs per DOF (pehlivan2013: 80)", 1, 100000),
    LawParam("sl_rbf_sigma", 0.05, "RBF smoothing constant σ [rad] (pehlivan2013: not given)", 1e-6, 1e3),
    LawParam("sl_rbf_min", [-0.4], "RBF centres from (per joint) [rad]", -1e3, 1e3),
    LawParam("sl_rbf_max", [0.4], "RBF centres to (per joint) [rad]", -1e3, 1e3),
    LawParam("sl_theta_bound", 1000.0, "bound on every adapted parameter", 1e-9, 1e12),
    # limb_impedance (akdogan2011 exercise modes; rehab_hmi rules set them per exercise)
    LawParam("li_joint", -1.0, "limb_impedance: index of the exercise joint (-1 = none)", -1.0, 100.0),
    LawParam("li_limb_gravity", 0.0, "limb_impedance: share of the limb's weight the robot carries on the exercise "
             "joint (rules: limb_gravity)", 0.0, 1.0),
    LawParam("li_friction_comp", 0.0, "limb_impedance: viscous friction compensated [N m s/rad]", 0.0, 1e4),
    LawParam("li_load_torque", 0.0, "limb_impedance: constant torque on the limb, exercise joint [N m] "
             "(isometric: F_g l_calf)", -1e4, 1e4),
    LawParam("li_rom_min", -1000.0, "limb_impedance: ROM wall, lower [rad]", -1e3, 1e3),
    LawParam("li_rom_max", 1000.0, "limb_impedance: ROM wall, upper [rad]", -1e3, 1e3),
    LawParam("li_wall_stiffness", 0.0, "limb_impedance: ROM wall stiffness [N m/rad]", 0.0, 1e7),
    LawParam("li_wall_damping", 0.0, "limb_impedance: ROM wall damping [N m s/rad]", 0.0, 1e6),
    LawParam("li_iso_speed", 0.0, "limb_impedance: isokinetic set speed [rad/s] (0 = off)", 0.0, 100.0),
    LawParam("li_iso_gain", 400.0, "limb_impedance: isokinetic resistance per rad/s above the set speed "
             "[N m s/rad]", 0.0, 1e6),
    LawParam("li_force_filter_s", 0.01, "limb_impedance: time constant of the sensed-torque filter [s]", 0.0, 1.0),
    LawParam("li_force_gain", 1.0, "limb_impedance: gain on the sensed torque in the impedance", 0.0, 10.0),
    LawParam("li_iso_cancel", 1.0, "limb_impedance: share of the sensed push cancelled above the isokinetic "
             "speed", 0.0, 1.0),
    LawParam("li_calf_estimate", 0.0, "limb_impedance: 1 = add the unsensed calf sensor's share from the limb "
             "model (hip exercises sense the thigh only)", 0.0, 1.0),
    LawParam("switch_blend_s", 0.1, "bumpless switch: the torque difference at a law switch decays with this "
             "time constant [s]", 0.0, 10.0),
]

DEFAULTS: dict[str, Any] = {p.name: p.default for p in LAW_PARAMETERS}
