"""Simulated sensors: joint encoders and the zhang2011 pedal force sensor.

Pedal force convention: the reported force is the force the limb applies ON
the pedal, in world axes (x forward, y lateral, z up), in newtons.
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from rehab_contracts.robot_model import RobotModel
from rehab_contracts.zhang2011_model import DEFAULT_PARAMS as LEG
from rehab_contracts.zhang2011_model import solve_2x2, static_pedal_force


class Encoder:
    """Joint encoder quantising positions to ``resolution`` (0 = ideal): one
    quantum for every joint, or one per joint (rad for a rotary encoder, m
    for a linear one).

    Raises:
        ValueError: if a resolution is negative or not finite.
    """

    def __init__(self, resolution: float | Sequence[float]) -> None:
        values = [float(r) for r in resolution] if isinstance(resolution, Sequence) else [float(resolution)]
        for res in values:
            if not math.isfinite(res) or res < 0.0:
                raise ValueError(f"encoder resolution must be finite and >= 0, got {res}")
        self._per_joint = values if len(set(values)) > 1 else None
        self.resolution_rad = values[0] if values else 0.0

    def read(self, q: np.ndarray) -> np.ndarray:
        """round(q / res) · res; a copy of q when the resolution is 0."""
        q = np.asarray(q, dtype=float)
        if self._per_joint is not None:
            return np.array([_quantise(x, res) for x, res in zip(q.tolist(), self._per_joint, strict=True)])
        res = self.resolution_rad
        if res == 0.0:
            return q.copy()
        # joint by joint in floats; round() rounds half to even, as np.round (an inf or NaN passes)
        return np.array([round(r) * res if math.isfinite(r := x / res) else r * res for x in q.tolist()])


def _quantise(x: float, res: float) -> float:
    if res == 0.0:
        return x
    r = x / res
    return round(r) * res if math.isfinite(r) else r * res


_NOISE_BLOCK = 64   # noise samples drawn at once (1024 at once took ~0.25 ms: the slowest period of its 1024)


class _ForceSensor:
    """What both force sensors share: the reading of a true force (world axes,
    the force the limb applies ON the sensor) with bias, tare and seeded noise:

        read(q, τ_h) = true_force(q, τ_h) + bias − tare offset + N(0, σ² I₃)
    """

    noise_std_n: float
    bias_n: np.ndarray
    _offset: np.ndarray
    _rng: np.random.Generator

    def _init_reading(self, noise_std_n: float, bias_n, seed: int) -> None:
        noise = float(noise_std_n)
        if not math.isfinite(noise) or noise < 0.0:
            raise ValueError(f"noise_std_n must be finite and >= 0, got {noise}")
        bias = np.asarray(bias_n, dtype=float)
        if bias.shape != (3,) or not np.all(np.isfinite(bias)):
            raise ValueError(f"bias_n must be 3 finite values, got {bias_n!r}")
        self.noise_std_n = noise
        self.bias_n = bias
        self._offset = np.zeros(3)
        self._rng = np.random.default_rng(seed)
        self._noise: list[list[float]] = []     # noise drawn ahead, next reading's first

    def _true_xyz(self, q: np.ndarray, tau_h: np.ndarray) -> tuple[float, float, float]:
        raise NotImplementedError

    def true_force(self, q: np.ndarray, tau_h: np.ndarray) -> np.ndarray:
        """Noise- and bias-free force on the sensor (3,) [N]."""
        return np.array(self._true_xyz(q, tau_h))

    def read(self, q: np.ndarray, tau_h: np.ndarray) -> np.ndarray:
        """Measured force (3,) [N]: true force + bias − tare offset + seeded Gaussian noise."""
        (fx, fy, fz), (bx, by, bz), (ox, oy, oz) = self._true_xyz(q, tau_h), self.bias_n.tolist(), self._offset.tolist()
        if self.noise_std_n > 0.0:
            nx, ny, nz = self._next_noise()
            return np.array([fx + bx - ox + nx, fy + by - oy + ny, fz + bz - oz + nz])
        return np.array([fx + bx - ox, fy + by - oy, fz + bz - oz])

    def _next_noise(self) -> list[float]:
        """The next reading's N(0, σ² I₃) sample. Drawn from the generator in blocks:
        the same numbers, in the same order, as one draw of 3 per reading."""
        if not self._noise:
            self._noise = self._rng.normal(0.0, self.noise_std_n, (_NOISE_BLOCK, 3)).tolist()[::-1]
        return self._noise.pop()

    def tare(self) -> None:
        """Zero the sensor offset; in simulation this removes the bias."""
        self._offset = self.bias_n.copy()


class PedalForceSensor(_ForceSensor):
    """Force sensor under the foot pedal of the zhang2011 leg (eqs. 6-7).

    Convention: the reported force is the force the limb applies ON the pedal,
    in world axes (x forward, z up). At rest the leg's weight presses down
    with the eq. 6 magnitude, F_static = (0, 0, −Fs(q)). A voluntary joint
    torque τ_h adds the force F_h that solves Jᵀ F_h = τ_h, J = planar (x, z)
    foot Jacobian (least squares, robust near the straight-leg singularity):

        true_force(q, τ_h) = F_static(q) + (F_h,x, 0, F_h,z)
        read(q, τ_h)       = true_force + bias − tare offset + N(0, σ² I₃)

    m_thigh and m_crus (eq. 6's m_t, m_c) are not given by the paper; they
    default to m1 = 15.2 kg and m2 = 12.51 kg.

    Tare: on a real device tare() zeroes the reading at the tare moment, so
    afterwards the reading is relative to the tare pose; the plant's tare
    service calls it only with the limb off the pedal, where the reading is
    the bias alone. In simulation the limb is never off the pedal, so tare()
    simply removes the bias (the static weight stays in the reading, as the
    estimator expects). Noise is seeded (``np.random.default_rng(seed)``) and
    repeatable.

    Raises:
        ValueError: negative/non-finite noise, bias not 3 finite values, or a
            model that is not a 2-joint chain to ``frame``.
    """

    def __init__(
        self,
        model: RobotModel,
        frame: str = "foot",
        m_thigh: float = LEG.m1,
        m_crus: float = LEG.m2,
        noise_std_n: float = 0.5,
        bias_n: tuple[float, float, float] | np.ndarray = (0.0, 0.0, 0.0),
        seed: int = 0,
    ) -> None:
        lengths = model.link_lengths(frame)
        if len(lengths) != 2:
            raise ValueError(f"PedalForceSensor needs a 2-link leg, got link lengths {lengths}")
        self._init_reading(noise_std_n, bias_n, seed)
        self.model = model
        self.frame = frame
        self.a1, self.a2 = lengths
        self.m_thigh = float(m_thigh)
        self.m_crus = float(m_crus)

    def static_force(self, q: np.ndarray) -> np.ndarray:
        """F_static = (0, 0, −Fs(q)) [N], zhang2011 eq. 6."""
        return np.array([0.0, 0.0, -self._fs(q)])

    def _fs(self, q: np.ndarray) -> float:
        return static_pedal_force(q, self.a1, self.a2, self.m_thigh, self.m_crus, self.model.g)

    def _true_xyz(self, q: np.ndarray, tau_h: np.ndarray) -> tuple[float, float, float]:
        """F_static + (F_h,x, 0, F_h,z) [N]."""
        f_x, f_z = self.voluntary_force(q, tau_h)
        return f_x, 0.0, -self._fs(q) + f_z

    def voluntary_force(self, q: np.ndarray, tau_h: np.ndarray) -> tuple[float, float]:
        """F_h = (F_h,x, F_h,z) [N] solving Jᵀ F_h = τ_h, J the planar foot Jacobian.

        Jᵀ is 2×2: solved in closed form; least squares where it is singular
        to round-off (the straight leg), as ``lstsq`` does."""
        jac = self.model.planar_jacobian(q, self.frame)
        (a, b), (c, d) = jac.tolist()           # J = [[a, b], [c, d]]
        t0, t1 = np.asarray(tau_h, dtype=float).tolist()
        if abs(a * d - b * c) > 1e-12 * (a * a + b * b + c * c + d * d):
            return solve_2x2(a, c, b, d, t0, t1)  # Jᵀ = [[a, c], [b, d]]
        f_h = np.linalg.lstsq(jac.T, np.array([t0, t1]), rcond=None)[0]
        return float(f_h[0]), float(f_h[1])


class ContactForceSensor(_ForceSensor):
    """Force sensor at the limb's contact point of any robot (pan2013: the 3-D
    force sensor on the WAM's end effector under the arm support).

    Convention as for the pedal: the force the limb applies ON the sensor,
    world axes, newtons. The limb's weight rests on the support:
    F_static = (0, 0, −m g) with m = ``static_mass_kg`` (it produces no torque
    about a vertical axis). A patient joint torque τ_h (voluntary effort,
    disturbance) adds the minimum-norm force F_h with J_vᵀ F_h = τ_h, J_v the
    3×n linear Jacobian of ``frame`` (least squares):

        read(q, τ_h) = F_static + F_h + bias − tare offset + N(0, σ² I₃)

    The limb's own inertia is part of the robot's rigid body (the URDF), so
    the sensor does not read its inertial reaction: it reads what the
    patient's muscles add. Noise is seeded (``default_rng(seed)``), tare
    removes the bias.
    """

    def __init__(self, model: RobotModel, frame: str, noise_std_n: float = 0.2,
                 bias_n: tuple[float, float, float] | np.ndarray = (0.0, 0.0, 0.0), seed: int = 0,
                 static_mass_kg: float = 0.0) -> None:
        model.frame_id(frame)  # raises for an unknown frame
        self._init_reading(noise_std_n, bias_n, seed)
        if not math.isfinite(static_mass_kg) or static_mass_kg < 0:
            raise ValueError(f"static_mass_kg must be finite and >= 0, got {static_mass_kg}")
        self.model = model
        self.frame = frame
        self.static_mass_kg = float(static_mass_kg)

    def _true_xyz(self, q: np.ndarray, tau_h: np.ndarray) -> tuple[float, float, float]:
        """F_h + F_static [N]."""
        jac = self.model.frame_jacobian(q, self.frame)[:3]   # (6, n) also for a 1-joint robot
        tau_h = np.asarray(tau_h, dtype=float)
        jtj = jac.T @ jac
        if self.model.nq == 1 and jtj[0, 0] != 0.0:
            # One joint: JᵀJ is a number, LAPACK's 1×1 solve is this division (to the bit),
            # and J x has one product per row.
            x = float(tau_h[0]) / float(jtj[0, 0])
            f_h = [j * x for j in jac[:, 0].tolist()]
        else:
            try:  # minimum-norm solution J (JᵀJ)⁻¹ τ; least squares where JᵀJ is singular
                f_h = (jac @ np.linalg.solve(jtj, tau_h)).tolist()
            except np.linalg.LinAlgError:
                f_h = np.linalg.lstsq(jac.T, tau_h, rcond=None)[0].tolist()
        fx, fy, fz = f_h
        return fx + 0.0, fy + 0.0, fz + -self.static_mass_kg * self.model.g
