"""Physiotherobot's two force/torque sensors, at the thigh and the calf
(akdogan2011 section 3.1.2.2: "voluntary and involuntary forces exerted by
the patient and forces applied by the PT to the patient are measured via
these sensors").

Convention (as the pedal sensor and the impedance law): the reported force is
the force the limb applies ON the sensor, world axes, newtons.

What the sensors carry. The limb (thigh and calf, from the patient's data)
rests in the robot's braces; the patient's muscles τ_h and the therapist's
hand τ_t act on the limb. The limb's own equation of motion leaves, as the
generalised force it passes to the robot,

    τ_s = τ_h + τ_t − ID_limb(q, q̇, q̈),

with q̈ the acceleration over the last period. The braces make the structure
statically indeterminate; the split is: the calf sensor carries the knee row
(the calf is the only body of the knee row, so this is exact) with the least
force, perpendicular to the calf; the thigh sensor carries what is left of
the hip rows (abduction, flexion), again with the least force. Then
J_thighᵀ F_thigh + J_calfᵀ F_calf = τ_s exactly.

Readings add a bias (removed by :meth:`tare`) and seeded Gaussian noise.
"""
from __future__ import annotations

import math

import numpy as np

from rehab_contracts.limb_split import split_model
from rehab_contracts.robot_model import RobotModel

SENSOR_FRAMES = {"thigh": "thigh_sensor", "calf": "calf_sensor"}


class LimbForceSensors:
    """Thigh and calf sensors of a Physiotherobot model with ``*_limb`` links.

    Raises:
        ValueError: a model without the sensor frames or the knee joint, or bad noise.
    """

    def __init__(self, model: RobotModel, noise_std_n: float = 0.2, bias_n: dict[str, tuple] | None = None,
                 seed: int = 0, knee_joint: str = "knee_flexion") -> None:
        for f in SENSOR_FRAMES.values():
            model.frame_id(f)
        if knee_joint not in model.joint_names:
            raise ValueError(f"LimbForceSensors needs a joint {knee_joint!r}; the model has {model.joint_names}")
        noise = float(noise_std_n)
        if not math.isfinite(noise) or noise < 0:
            raise ValueError(f"noise_std_n must be finite and >= 0, got {noise_std_n}")
        self.model = model
        self.robot, self.limb, self.has_limb = split_model(model)
        self.knee = model.joint_names.index(knee_joint)
        self.hip = [i for i in range(model.nq) if i != self.knee]
        self.noise_std_n = noise
        self.bias = {k: np.asarray((bias_n or {}).get(k, (0.0, 0.0, 0.0)), dtype=float) for k in SENSOR_FRAMES}
        for k, b in self.bias.items():
            if b.shape != (3,) or not np.all(np.isfinite(b)):
                raise ValueError(f"bias of the {k} sensor must be 3 finite values")
        self.offset = {k: np.zeros(3) for k in SENSOR_FRAMES}
        self.rng = np.random.default_rng(seed)
        self.tared = False

    def transmitted(self, q: np.ndarray, v: np.ndarray, a: np.ndarray, tau_limb: np.ndarray) -> np.ndarray:
        """τ_s = τ_h + τ_t − ID_limb(q, q̇, q̈) [N m]."""
        ident = self.limb.inverse_dynamics(q, v, a) if self.has_limb else np.zeros(self.model.nq)
        return np.asarray(tau_limb, dtype=float) - ident

    def split(self, q: np.ndarray, tau_s: np.ndarray) -> dict[str, np.ndarray]:
        """The true forces (no bias, no noise) on the thigh and calf sensors."""
        j_calf = self.model.frame_jacobian(q, SENSOR_FRAMES["calf"])[:3]
        j_thigh = self.model.frame_jacobian(q, SENSOR_FRAMES["thigh"])[:3]
        col = j_calf[:, self.knee]
        n2 = float(col @ col)
        f_calf = col * (tau_s[self.knee] / n2) if n2 > 1e-12 else np.zeros(3)
        rest = tau_s - j_calf.T @ f_calf
        jh = j_thigh[:, self.hip]
        f_thigh = np.linalg.lstsq(jh.T, rest[self.hip], rcond=None)[0]
        return {"thigh": f_thigh, "calf": f_calf}

    def read(self, q: np.ndarray, v: np.ndarray, a: np.ndarray, tau_limb: np.ndarray) -> dict[str, np.ndarray]:
        """Readings {sensor: force (3,)} [N]."""
        out = self.split(q, self.transmitted(q, v, a, tau_limb))
        for k in out:
            out[k] = out[k] + self.bias[k] - self.offset[k]
            if self.noise_std_n > 0:
                out[k] = out[k] + self.rng.normal(0.0, self.noise_std_n, 3)
        return out

    def tare(self) -> None:
        """Zero the sensors' offsets (in simulation: remove the bias; the limb's load stays in the reading)."""
        self.offset = {k: b.copy() for k, b in self.bias.items()}
        self.tared = True
