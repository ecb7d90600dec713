"""Thin Pinocchio wrapper used by the controller, the interpolator and the plant.

One :class:`RobotModel` holds one ``pinocchio.Model`` and one ``pinocchio.Data``
(these functions are called at 1 kHz from Python, so no Data is created per
call). Every method takes and returns float ``np.ndarray``; every result is a
fresh array (Pinocchio's bindings return the Data buffers by value), so a later
call never changes an array the caller holds, and no second copy is made.

Conventions: SI units, radians; gravity 9.81 m/s^2 along -z of the world.
For the zhang2011 leg (``rehab_hw_sim/urdf/zhang2011_leg.urdf``) the model
reproduces the paper's nominal model M0, V0, G0 (docs/papers.md "zhang2011"):
``mass_matrix`` = M0, ``coriolis`` = V0 q̇, ``gravity`` = G0.

Only Euclidean configuration spaces (nq == nv: revolute/prismatic joints) are
supported, which is what the rehabilitation robots of docs/papers.md need.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

GRAVITY_MPS2: float = 9.81
"""Magnitude of gravity used by every model (docs/papers.md: g = 9.81)."""

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class RobotModel:
    """Pinocchio model + data of a fixed-base serial robot loaded from URDF.

    Attributes:
        joint_names: joint names in the order of the model's q.
        nq: number of configuration variables (== nv).
        lower, upper: position limits [rad] from the URDF.
        effort_limit: torque limits [N m] from the URDF.
        velocity_limit: velocity limits [rad/s] from the URDF.
        urdf: the URDF XML text the model was built from.
        g: gravity magnitude [m/s^2] (acting along -z).
        model, data: the underlying ``pinocchio.Model`` and its one ``Data``.
    """

    def __init__(self, model: pin.Model, urdf: str) -> None:
        """Wrap an already-built Pinocchio ``model``; prefer the factories."""
        if model.nq != model.nv:
            raise ValueError(
                f"RobotModel supports only nq == nv joints, got nq={model.nq}, nv={model.nv}"
            )
        model.gravity = pin.Motion(np.array([0.0, 0.0, -GRAVITY_MPS2]), np.zeros(3))
        self.model: pin.Model = model
        self.data: pin.Data = model.createData()
        self.urdf: str = urdf
        self.g: float = GRAVITY_MPS2
        self.joint_names: list[str] = [str(n) for n in model.names[1:]]
        self.nq: int = int(model.nq)
        self.lower: np.ndarray = np.array(model.lowerPositionLimit, dtype=float)
        self.upper: np.ndarray = np.array(model.upperPositionLimit, dtype=float)
        self.effort_limit: np.ndarray = np.array(model.effortLimit, dtype=float)
        self.velocity_limit: np.ndarray = np.array(model.velocityLimit, dtype=float)
        self._frame_ids: dict[str, int] = {}
        self._link_lengths: dict[str, list[float]] = {}
        self._zero_v: np.ndarray = np.zeros(model.nv)
        self._tril = np.tril_indices(model.nv, -1)

    # ------------------------------------------------------------------ factories
    @classmethod
    def from_urdf_string(cls, xml: str) -> RobotModel:
        """Build from URDF XML text (``pinocchio.buildModelFromXML``), fixed base."""
        return cls(pin.buildModelFromXML(xml), xml)

    @classmethod
    def from_urdf_file(cls, path: str | Path) -> RobotModel:
        """Build from a URDF file path."""
        return cls.from_urdf_string(Path(path).read_text(encoding="utf-8"))

    def with_payload(self, frame: str, mass_kg: float) -> "RobotModel":
        """A copy of this model with a point mass at `frame` (e.g. the relaxed
        hand's 1 kg at the wrist handle, pehlivan2013). The URDF text stays the
        one without it: what the plant simulates, not what it publishes."""
        if not np.isfinite(mass_kg) or mass_kg < 0:
            raise ValueError(f"payload mass must be finite and >= 0, got {mass_kg}")
        model = self.model.copy()
        fid = self.frame_id(frame)
        f = model.frames[fid]
        model.inertias[f.parentJoint] += pin.Inertia(float(mass_kg), f.placement.translation.copy(), np.zeros((3, 3)))
        return RobotModel(model, self.urdf)

    # ------------------------------------------------------------------ helpers
    def frame_id(self, frame: str) -> int:
        """Pinocchio id of ``frame`` (cached); ValueError if the model has no such frame."""
        fid = self._frame_ids.get(frame)
        if fid is None:
            if not self.model.existFrame(frame):
                names = [f.name for f in self.model.frames]
                raise ValueError(f"unknown frame {frame!r}; the model has {names}")
            fid = int(self.model.getFrameId(frame))
            self._frame_ids[frame] = fid
        return fid

    # ------------------------------------------------------------------ dynamics
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia matrix M(q) (CRBA, symmetrised); zhang2011 M0."""
        m = pin.crba(self.model, self.data, np.asarray(q, dtype=float))
        # CRBA fills the upper triangle; mirror it (cached indices: np.triu
        # twice cost 20x the CRBA itself at 1 kHz).
        low = self._tril
        m[low] = m.T[low]
        return m

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Generalised gravity torque g(q) (the torque that holds the robot still); zhang2011 G0."""
        return pin.computeGeneralizedGravity(self.model, self.data, np.asarray(q, dtype=float))

    def nonlinear_effects(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """C(q, v) v + g(q) (RNEA with zero acceleration); zhang2011 V0 q̇ + G0."""
        return pin.nonLinearEffects(self.model, self.data, np.asarray(q, dtype=float), np.asarray(v, dtype=float))

    def coriolis(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Coriolis/centrifugal torque C(q, v) v only (= nle - g); zhang2011 V0 q̇."""
        q = np.asarray(q, dtype=float)
        nle = pin.nonLinearEffects(self.model, self.data, q, np.asarray(v, dtype=float))
        return nle - pin.computeGeneralizedGravity(self.model, self.data, q)

    def coriolis_matrix(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Coriolis matrix C(q, v) with Ṁ - 2C skew-symmetric (for Slotine-Li laws)."""
        return pin.computeCoriolisMatrix(self.model, self.data, np.asarray(q, dtype=float),
                                         np.asarray(v, dtype=float))

    def inverse_dynamics(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """τ = M(q) a + C(q, v) v + g(q) (RNEA)."""
        return pin.rnea(self.model, self.data, np.asarray(q, dtype=float), np.asarray(v, dtype=float),
                        np.asarray(a, dtype=float))

    def forward_dynamics(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """q̈ = M(q)^-1 (τ - C(q, v) v - g(q)) (ABA)."""
        return pin.aba(self.model, self.data, np.asarray(q, dtype=float), np.asarray(v, dtype=float),
                       np.asarray(tau, dtype=float))

    # ------------------------------------------------------------------ kinematics
    def frame_position(self, q: np.ndarray, frame: str) -> np.ndarray:
        """World position (3,) of ``frame``'s origin [m]."""
        fid = self.frame_id(frame)
        pin.forwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        return pin.updateFramePlacement(self.model, self.data, fid).translation.copy()

    def frame_jacobian(self, q: np.ndarray, frame: str) -> np.ndarray:
        """Frame Jacobian (6, nq), rows [linear; angular], in LOCAL_WORLD_ALIGNED."""
        fid = self.frame_id(frame)
        jac = pin.computeFrameJacobian(self.model, self.data, np.asarray(q, dtype=float), fid, _LWA)
        return jac.reshape(6, self.nq)  # (6,) for a 1-joint robot otherwise

    def frame_jacobian_dot_times_v(self, q: np.ndarray, v: np.ndarray, frame: str) -> np.ndarray:
        """Acceleration drift J̇(q, v) v (6,), [linear; angular], LOCAL_WORLD_ALIGNED.

        The linear part is the classical (not spatial) acceleration of the
        frame origin at zero joint acceleration, so that ẍ = J q̈ + J̇ q̇.
        """
        fid = self.frame_id(frame)
        pin.forwardKinematics(self.model, self.data, np.asarray(q, dtype=float), np.asarray(v, dtype=float),
                              self._zero_v)
        pin.updateFramePlacement(self.model, self.data, fid)
        acc = pin.getFrameClassicalAcceleration(self.model, self.data, fid, _LWA)
        return np.concatenate((acc.linear, acc.angular))

    def planar_jacobian(self, q: np.ndarray, frame: str) -> np.ndarray:
        """Rows x and z of the linear frame Jacobian (2, nq), for planar (x-z) robots."""
        fid = self.frame_id(frame)
        jac = pin.computeFrameJacobian(self.model, self.data, np.asarray(q, dtype=float), fid, _LWA)
        return jac[0:3:2]

    def link_lengths(self, end_frame: str = "foot") -> list[float]:
        """Distances [m] between consecutive joint origins, then last joint → ``end_frame``.

        Computed once per frame at the neutral configuration (the distances are
        configuration-independent for a serial chain) and cached. For the
        zhang2011 leg: [a1, a2] = [0.42, 0.41]; used by the closed-form IK of
        :mod:`rehab_contracts.zhang2011_model`.
        """
        cached = self._link_lengths.get(end_frame)
        if cached is None:
            data = self.model.createData()
            pin.forwardKinematics(self.model, data, pin.neutral(self.model))
            fid = self.frame_id(end_frame)
            pin.updateFramePlacement(self.model, data, fid)
            points = [data.oMi[j].translation for j in range(1, self.model.njoints)]
            points.append(data.oMf[fid].translation)
            cached = [float(np.linalg.norm(b - a)) for a, b in zip(points[:-1], points[1:], strict=False)]
            self._link_lengths[end_frame] = cached
        return list(cached)
