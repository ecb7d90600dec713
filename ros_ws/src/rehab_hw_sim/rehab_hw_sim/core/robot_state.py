"""Joint positions -> the transforms of every URDF joint, as robot_state_publisher gives them.

For each ``<joint>`` of the URDF, the transform from its parent link's frame
to its child link's frame: ``parent_T_child = (world_T_parent)^-1 world_T_child``
from Pinocchio's forward kinematics of the links' frames. Moving joints
(revolute, continuous, prismatic and the mimic joints that follow them) go
to ``/tf`` at each published state; fixed joints go to ``/tf_static`` once
(their transform never changes), which is what robot_state_publisher does.

No rclpy: the broadcaster node (``robot_state_broadcaster``) turns these into
``tf2_msgs/TFMessage``; the tests compare them with :meth:`RobotModel.frame_position`.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from rehab_contracts.robot_model import RobotModel
from rehab_contracts.urdf_description import joints, parse


@dataclass(frozen=True)
class Transform:
    """``parent_T_child``: translation [m] and unit quaternion (x, y, z, w)."""

    parent: str
    child: str
    translation: tuple[float, float, float]
    rotation: tuple[float, float, float, float]


def _transform(parent: str, child: str, m: pin.SE3) -> Transform:
    x, y, z, w = (float(c) for c in pin.Quaternion(m.rotation).coeffs())
    t = m.translation
    return Transform(parent, child, (float(t[0]), float(t[1]), float(t[2])), (x, y, z, w))


class RobotStateTransforms:
    """The URDF's joint transforms for a :class:`RobotModel` (one Data of its own)."""

    def __init__(self, robot: RobotModel) -> None:
        self.robot = robot
        self.data = robot.model.createData()
        table = joints(parse(robot.urdf))
        ids: dict[str, int] = {}
        for f_id, f in enumerate(robot.model.frames):
            if f.type == pin.FrameType.BODY:
                ids.setdefault(str(f.name), f_id)
        missing = sorted({n for j in table for n in (j.parent, j.child)} - set(ids))
        if missing:
            raise ValueError(f"links {missing} have no frame in the Pinocchio model")
        self._moving = [(j.parent, j.child, ids[j.parent], ids[j.child]) for j in table if j.type != "fixed"]
        self._fixed = [(j.parent, j.child, ids[j.parent], ids[j.child]) for j in table if j.type == "fixed"]
        self.moving_joints = [j.name for j in table if j.type != "fixed"]
        self.fixed_joints = [j.name for j in table if j.type == "fixed"]

    def _placements(self, q: Sequence[float]) -> None:
        pin.framesForwardKinematics(self.robot.model, self.data, self.robot.configuration(np.asarray(q, float)))

    def _relative(self, rows: list) -> list[Transform]:
        of = self.data.oMf
        return [_transform(p, c, of[ip].actInv(of[ic])) for p, c, ip, ic in rows]

    def moving(self, q: Sequence[float]) -> list[Transform]:
        """Transforms of the moving joints (``/tf``) at coordinates `q` (the model's joint order)."""
        self._placements(q)
        return self._relative(self._moving)

    def static(self) -> list[Transform]:
        """Transforms of the fixed joints (``/tf_static``); they do not depend on q."""
        self._placements(np.zeros(self.robot.nq))
        return self._relative(self._fixed)


def compose(transforms: Sequence[Transform], root: str, frame: str) -> np.ndarray:
    """The 4x4 pose of `frame` in `root` by chaining `transforms` (what a TF
    listener does): for checking a recorded ``/tf`` against forward kinematics."""
    by_child = {t.child: t for t in transforms}
    pose = np.eye(4)
    f = frame
    while f != root:
        t = by_child.get(f)
        if t is None:
            raise ValueError(f"no transform chain from {root!r} to {frame!r} (stuck at {f!r})")
        x, y, z, w = t.rotation
        m = np.eye(4)
        m[:3, :3] = pin.Quaternion(w, x, y, z).toRotationMatrix()
        m[:3, 3] = t.translation
        pose = m @ pose
        f = t.parent
    return pose
