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
    LawParam("switch_blend_s", 0.1, "bumpless switch: the torque difference at a law switch decays with this "
             "time constant [s]", 0.0, 10.0),
]

DEFAULTS: dict[str, Any] = {p.name: p.default for p in LAW_PARAMETERS}
