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

Coordinates: one per commanded joint, in the URDF's order (``joint_names``):
an angle [rad] for revolute and continuous joints, a displacement [m] for
prismatic ones. A continuous joint is a unit complex number in Pinocchio
(nq = 2, nv = 1); here it is its angle, unwrapped (never reduced to
[-pi, pi)), converted to (cos, sin) inside each call, so the plant integrates
it on the real line and the analysis sees no 2 pi jumps. A mimic joint is
followed (Pinocchio's JointModelMimic: q = multiplier q_leader + offset) and
is not a coordinate. Fixed joints are merged into their parent body.

Loading completes the URDF first (:mod:`rehab_contracts.urdf_description`:
missing or zero limits filled, each with a warning naming the joint, kept in
``warnings`` and logged), and refuses a moving joint that carries no inertia
(a link without ``<inertial>`` at the end of a chain): its mass matrix would
be singular and the simulation would produce NaN states.
"""
from __future__ import annotations

import logging
import math
from pathlib import Path

import numpy as np
import pinocchio as pin

from rehab_contracts.urdf_description import LimitFill, complete_limits

GRAVITY_MPS2: float = 9.81
"""Magnitude of gravity used by every model (docs/papers.md: g = 9.81)."""

INERTIA_FLOOR: float = 1e-9
"""A joint whose diagonal of M(q) stays below this [kg m^2 or kg] moves no inertia (refused)."""

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_LOG = logging.getLogger("rehab.robot_model")
_CONTINUOUS = ("JointModelRUBX", "JointModelRUBY", "JointModelRUBZ", "JointModelRevoluteUnboundedUnaligned")
_PRISMATIC = ("JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned")
_REVOLUTE = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned")
UNITS: dict[str, tuple[str, str]] = {"revolute": ("rad", "N m"), "continuous": ("rad", "N m"),
                                     "prismatic": ("m", "N")}
"""Position and effort unit of each joint kind."""


def _kind(joint: pin.JointModel) -> str:
    name = joint.shortname()
    if name in _REVOLUTE:
        return "revolute"
    if name in _CONTINUOUS:
        return "continuous"
    if name in _PRISMATIC:
        return "prismatic"
    if name == "JointModelMimic":
        return "mimic"
    raise ValueError(f"joint type {name} is not supported: a fixed-base serial robot of revolute, continuous "
                     "and prismatic joints only")


def _build(xml: str) -> pin.Model:
    try:
        return pin.buildModelFromXML(xml, mimic=True)
    except (RuntimeError, ValueError) as exc:
        raise ValueError(f"Pinocchio cannot build the URDF: {exc}") from exc


class RobotModel:
    """Pinocchio model + data of a fixed-base serial robot loaded from URDF.

    Attributes:
        joint_names: commanded joints in the order of the coordinates q.
        joint_kinds: per joint "revolute", "continuous" or "prismatic".
        position_units, effort_units: per joint "rad"/"m" and "N m"/"N".
        mimic_joints: followed joints: name -> (leader, multiplier, offset).
        nq: number of coordinates (one per commanded joint; Pinocchio's nv).
        lower, upper: position limits [rad or m] (continuous: -inf, inf).
        effort_limit: torque [N m] or force [N] limits.
        velocity_limit: velocity limits [rad/s or m/s].
        urdf: the (completed) URDF XML text the model was built from.
        warnings: what completing the URDF filled in (one line per joint and limit).
        g: gravity magnitude [m/s^2] (acting along -z).
        model, data: the underlying ``pinocchio.Model`` and its one ``Data``.
    """

    def __init__(self, model: pin.Model, urdf: str, warnings: list[str] | None = None) -> None:
        """Wrap an already-built Pinocchio ``model``; prefer the factories."""
        model.gravity = pin.Motion(np.array([0.0, 0.0, -GRAVITY_MPS2]), np.zeros(3))
        self.model: pin.Model = model
        self.data: pin.Data = model.createData()
        self.urdf: str = urdf
        self.warnings: list[str] = list(warnings or [])
        self.g: float = GRAVITY_MPS2
        kinds = [(_kind(model.joints[j]), j) for j in range(1, model.njoints)]
        moving = [j for k, j in kinds if k != "mimic"]
        self.joint_names: list[str] = [str(model.names[j]) for j in moving]
        self.joint_kinds: list[str] = [k for k, _ in kinds if k != "mimic"]
        self.position_units: list[str] = [UNITS[k][0] for k in self.joint_kinds]
        self.effort_units: list[str] = [UNITS[k][1] for k in self.joint_kinds]
        self.mimic_joints: dict[str, tuple[str, float, float]] = {}
        for k, j in kinds:
            if k == "mimic":
                mj = model.joints[j].extract()
                leader = next((str(model.names[i]) for i in moving if model.joints[i].idx_v == mj.idx_v), "")
                self.mimic_joints[str(model.names[j])] = (leader, float(getattr(mj, "scaling", 1.0)),
                                                          float(getattr(mj, "offset", 0.0)))
        self.nq: int = int(model.nv)
        self.nv: int = int(model.nv)
        idx_q = [int(model.joints[j].idx_q) for j in moving]
        self._continuous = [(i, idx_q[i]) for i, k in enumerate(self.joint_kinds) if k == "continuous"]
        self._plain = model.nq == model.nv and not self._continuous
        self._idx_q = np.array(idx_q, dtype=int)
        lower = np.array([model.lowerPositionLimit[i] for i in idx_q], dtype=float)
        upper = np.array([model.upperPositionLimit[i] for i in idx_q], dtype=float)
        for i, _ in self._continuous:
            lower[i], upper[i] = -math.inf, math.inf
        self.lower: np.ndarray = lower
        self.upper: np.ndarray = upper
        self.effort_limit: np.ndarray = np.array(model.effortLimit, dtype=float)
        self.velocity_limit: np.ndarray = np.array(model.velocityLimit, dtype=float)
        self._frame_ids: dict[str, int] = {}
        self._link_lengths: dict[str, list[float]] = {}
        self._zero_v: np.ndarray = np.zeros(model.nv)
        self._tril = np.tril_indices(model.nv, -1)
        self._has_mimic = bool(self.mimic_joints)

    # ------------------------------------------------------------------ factories
    @classmethod
    def from_urdf_string(cls, xml: str, fill: LimitFill | None = None) -> RobotModel:
        """Build from URDF XML text, fixed base: the URDF completed first (missing
        limits filled from `fill`, warned about), then checked (a joint that
        moves no inertia is refused with its name)."""
        done = complete_limits(xml, fill, gravity_extent=_gravity_extent)
        for w in done.warnings:
            _LOG.warning("URDF: %s", w)
        robot = cls(_build(done.xml), done.xml, done.warnings)
        robot.check_inertia()
        return robot

    @classmethod
    def from_urdf_file(cls, path: str | Path, fill: LimitFill | None = None) -> RobotModel:
        """Build from a URDF file path."""
        return cls.from_urdf_string(Path(path).read_text(encoding="utf-8"), fill)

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
        return RobotModel(model, self.urdf, self.warnings)

    # ------------------------------------------------------------------ coordinates
    def configuration(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio's configuration vector (nq_pin) of the coordinates `q`:
        the same array for revolute/prismatic robots, (cos, sin) for each
        continuous joint."""
        q = np.asarray(q, dtype=float)
        if self._plain:
            return q
        cfg = np.zeros(self.model.nq)
        cfg[self._idx_q] = q
        for i, iq in self._continuous:
            cfg[iq], cfg[iq + 1] = math.cos(q[i]), math.sin(q[i])
        return cfg

    def neutral(self) -> np.ndarray:
        """The URDF's zero, moved inside the limits where zero is outside them."""
        return np.clip(np.zeros(self.nq), self.lower, self.upper)

    def check_inertia(self, samples: int = 8, seed: int = 0) -> None:
        """ValueError naming the first joint whose M(q) diagonal is (near) zero
        at the neutral pose or at `samples` seeded poses inside the limits,
        with the link that lacks an ``<inertial>``; or when M(q) is singular."""
        rng = np.random.default_rng(seed)
        lo = np.where(np.isfinite(self.lower), self.lower, -math.pi)
        hi = np.where(np.isfinite(self.upper), self.upper, math.pi)
        for q in [self.neutral(), *(rng.uniform(lo, hi) for _ in range(samples))]:
            m = self.mass_matrix(q)
            if not np.all(np.isfinite(m)):
                raise ValueError("the mass matrix is not finite: check the URDF's <inertial> values")
            bad = [i for i in range(self.nq) if not m[i, i] > INERTIA_FLOOR]
            if bad:
                name = self.joint_names[bad[0]]
                fid = self._child_frame(name)
                link = str(self.model.frames[fid].name) if fid else "?"
                raise ValueError(
                    f"joint '{name}' moves no inertia: link '{link}' (and what it carries) has no <inertial> "
                    f"mass or inertia about the joint's axis (M[{bad[0]},{bad[0]}] = {m[bad[0], bad[0]]:.3g}); "
                    "give the link an <inertial> with a mass and inertia, or make the joint fixed")
            try:
                np.linalg.cholesky(m)
            except np.linalg.LinAlgError as exc:
                raise ValueError(f"the mass matrix is singular at q = {np.round(q, 4).tolist()}: check the "
                                 "URDF's <inertial> values") from exc

    def _child_frame(self, joint: str) -> int:
        """The frame of the link `joint` moves (its child), 0 if none."""
        jid = int(self.model.getJointId(joint))
        for fid, f in enumerate(self.model.frames):
            if f.type == pin.FrameType.BODY and f.parentJoint == jid:
                return fid
        return 0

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
        m = pin.crba(self.model, self.data, self.configuration(q))
        # CRBA fills the upper triangle; mirror it (cached indices: np.triu
        # twice cost 20x the CRBA itself at 1 kHz).
        low = self._tril
        m[low] = m.T[low]
        return m

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Generalised gravity torque g(q) (the torque that holds the robot still); zhang2011 G0."""
        return pin.computeGeneralizedGravity(self.model, self.data, self.configuration(q))

    def nonlinear_effects(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """C(q, v) v + g(q) (RNEA with zero acceleration); zhang2011 V0 q̇ + G0."""
        return pin.nonLinearEffects(self.model, self.data, self.configuration(q), np.asarray(v, dtype=float))

    def coriolis(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Coriolis/centrifugal torque C(q, v) v only (= nle - g); zhang2011 V0 q̇."""
        q = self.configuration(q)
        nle = pin.nonLinearEffects(self.model, self.data, q, np.asarray(v, dtype=float))
        return nle - pin.computeGeneralizedGravity(self.model, self.data, q)

    def coriolis_matrix(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Coriolis matrix C(q, v) with Ṁ - 2C skew-symmetric (for Slotine-Li laws)."""
        return pin.computeCoriolisMatrix(self.model, self.data, self.configuration(q),
                                         np.asarray(v, dtype=float))

    def inverse_dynamics(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """τ = M(q) a + C(q, v) v + g(q) (RNEA)."""
        return pin.rnea(self.model, self.data, self.configuration(q), np.asarray(v, dtype=float),
                        np.asarray(a, dtype=float))

    def forward_dynamics(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """q̈ = M(q)^-1 (τ - C(q, v) v - g(q)) (ABA)."""
        if self._has_mimic:  # Pinocchio's ABA has no mimic joints: M q̈ = τ - C v - g (CRBA, Cholesky)
            rhs = np.asarray(tau, dtype=float) - self.nonlinear_effects(q, v)
            return np.linalg.solve(self.mass_matrix(q), rhs)
        return pin.aba(self.model, self.data, self.configuration(q), np.asarray(v, dtype=float),
                       np.asarray(tau, dtype=float))

    # ------------------------------------------------------------------ kinematics
    def frame_position(self, q: np.ndarray, frame: str) -> np.ndarray:
        """World position (3,) of ``frame``'s origin [m]."""
        fid = self.frame_id(frame)
        pin.forwardKinematics(self.model, self.data, self.configuration(q))
        return pin.updateFramePlacement(self.model, self.data, fid).translation.copy()

    def frame_jacobian(self, q: np.ndarray, frame: str) -> np.ndarray:
        """Frame Jacobian (6, nq), rows [linear; angular], in LOCAL_WORLD_ALIGNED."""
        fid = self.frame_id(frame)
        jac = pin.computeFrameJacobian(self.model, self.data, self.configuration(q), fid, _LWA)
        return jac.reshape(6, self.nq)  # (6,) for a 1-joint robot otherwise

    def frame_jacobian_dot_times_v(self, q: np.ndarray, v: np.ndarray, frame: str) -> np.ndarray:
        """Acceleration drift J̇(q, v) v (6,), [linear; angular], LOCAL_WORLD_ALIGNED.

        The linear part is the classical (not spatial) acceleration of the
        frame origin at zero joint acceleration, so that ẍ = J q̈ + J̇ q̇.
        """
        fid = self.frame_id(frame)
        pin.forwardKinematics(self.model, self.data, self.configuration(q), np.asarray(v, dtype=float),
                              self._zero_v)
        pin.updateFramePlacement(self.model, self.data, fid)
        acc = pin.getFrameClassicalAcceleration(self.model, self.data, fid, _LWA)
        return np.concatenate((acc.linear, acc.angular))

    def planar_jacobian(self, q: np.ndarray, frame: str) -> np.ndarray:
        """Rows x and z of the linear frame Jacobian (2, nq), for planar (x-z) robots."""
        fid = self.frame_id(frame)
        jac = pin.computeFrameJacobian(self.model, self.data, self.configuration(q), fid, _LWA)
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
            pin.forwardKinematics(self.model, data, self.configuration(np.zeros(self.nq)))
            fid = self.frame_id(end_frame)
            pin.updateFramePlacement(self.model, data, fid)
            points = [data.oMi[j].translation for j in range(1, self.model.njoints)]
            points.append(data.oMf[fid].translation)
            cached = [float(np.linalg.norm(b - a)) for a, b in zip(points[:-1], points[1:], strict=False)]
            self._link_lengths[end_frame] = cached
        return list(cached)


def _gravity_extent(xml: str, samples: int = 256, seed: int = 0) -> dict[str, float]:
    """Per commanded joint, the largest |g_i(q)| over `samples` seeded poses inside
    the limits of `xml` (whose limits other than effort are complete): what an
    effort limit filled in must exceed (rehab_contracts.urdf_description)."""
    robot = RobotModel(_build(xml), xml)
    rng = np.random.default_rng(seed)
    lo = np.where(np.isfinite(robot.lower), robot.lower, -math.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, math.pi)
    worst = np.zeros(robot.nq)
    for q in [robot.neutral(), *(rng.uniform(lo, hi) for _ in range(samples))]:
        worst = np.maximum(worst, np.abs(robot.gravity(q)))
    return {name: float(w) for name, w in zip(robot.joint_names, worst, strict=True)}
