"""robot_state_broadcaster: the loop's joint states as /tf, as robot_state_publisher does.

It reads the URDF on /robot_description (transient local, from the plant)
and the joint states on /joint_states, and publishes the transform of every
moving URDF joint (mimic joints included, from their leader) on /tf, stamped
with the joint state's stamp, at most every 1/``publish_rate_hz`` of that
stamp's time (so a lockstep session gives the same /tf every run); the fixed
joints' transforms go to /tf_static once per description. The kinematics is
``core/robot_state.py`` (Pinocchio's forward kinematics); this node only
moves messages. Composed with the loop (``processes:``), it gets the joint
states in-process and hands /tf to the recorder the same way.

A description it cannot load, or a joint state whose names do not match,
is rejected with a WARN on /diagnostics; the node goes on.
"""
from __future__ import annotations

import math
import struct

from builtin_interfaces.msg import Time
from geometry_msgs.msg import TransformStamped
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from rehab_contracts import cdr_layout
from rehab_contracts.diagnostics import WARN, Diagnostics
from rehab_contracts.node_main import run_node
from rehab_contracts.params import Param, declare_parameters
from rehab_contracts.qos import LATCHED_QOS, LOOP_DEPTH, LOOP_QOS
from rehab_contracts.rehab_node import RehabNode
from rehab_contracts.robot_model import RobotModel
from rehab_contracts.stamps import stamp_to_ns
from rehab_contracts.topics import JOINT_STATES, ROBOT_DESCRIPTION, TF, TF_STATIC
from rehab_hw_sim.core.robot_state import RobotStateTransforms, Transform

P = Param
PARAMETERS: list[Param] = [
    P("publish_rate_hz", 20.0, "publish /tf at most this often, in the joint states' stamp time [Hz] "
      "(robot_state_publisher's publish_frequency: 20)", 0.1, 10000.0),
    P("wait_subscribers", 0, "hold /tf until it has this many matched subscribers (the recorder)", 0, 100),
]


def to_msg(transforms: list[Transform], stamp) -> TFMessage:
    msg = TFMessage()
    for t in transforms:
        ts = TransformStamped()
        ts.header.stamp = stamp
        ts.header.frame_id = t.parent
        ts.child_frame_id = t.child
        ts.transform.translation.x, ts.transform.translation.y, ts.transform.translation.z = t.translation
        r = ts.transform.rotation
        r.x, r.y, r.z, r.w = t.rotation
        msg.transforms.append(ts)
    return msg


_STAMP = struct.Struct("<iI")       # CDR little endian (encapsulation 0x0001)
_STAMP_BE = struct.Struct(">iI")


class RobotStateBroadcasterNode(RehabNode):
    #: managed: what publishing a due state's transforms may take of a period's idle time [s]
    IDLE_BUDGET_S = 0.0004

    def __init__(self, **kwargs) -> None:
        super().__init__("robot_state_broadcaster", **kwargs)
        self.diag = Diagnostics(self, hardware_id="rehab_hw_sim")
        self.p = declare_parameters(self, PARAMETERS)
        self.period_ns = int(round(1e9 / float(self.p["publish_rate_hz"])))
        self.kinematics: RobotStateTransforms | None = None
        self.order: list[int] | None = None
        self.order_key: tuple[str, ...] | None = None     # the joint names the order was made for
        self.last_ns: int | None = None
        self.early: list[JointState] = []     # states before the description: handled when it comes
        self.held: list[TFMessage] = []       # /tf before its readers matched: published then
        self.pub = self.loop_publisher(TFMessage, TF, LOOP_QOS)
        self.pub_static = self.create_publisher(TFMessage, TF_STATIC, LATCHED_QOS)
        self.create_subscription(String, ROBOT_DESCRIPTION, self.on_description, LATCHED_QOS)
        # Serialized states (an observer of the loop, or raw from DDS): only the stamp is read of each, and
        # a state is decoded only when a transform is due (publish_rate_hz of stamp time, 20 Hz of 1 kHz).
        self.loop_subscription(JointState, JOINT_STATES, self.on_state_cdr, observer=True)
        # managed: a due state is decoded and its transforms published after the period, not inside it
        # (the loop's idle work, when IDLE_BUDGET_S is left; ~0.35 ms at 20 Hz was the slowest thing in a period)
        self._due: bytes | None = None
        self._tf_frames: tuple[tuple[str, str], ...] | None = None
        self._tf_layout: cdr_layout.Layout | None = None
        if self.manager is not None:
            self.manager.on_idle(self.publish_due, self, budget_s=self.IDLE_BUDGET_S)
        self.open_when_matched(self.pub, self.p["wait_subscribers"], self.publish_held)

    def publish_held(self) -> None:
        held, self.held = self.held, []
        for m in held:
            self.pub.publish(m)

    def on_description(self, msg: String) -> None:
        try:
            self.kinematics = RobotStateTransforms(RobotModel.from_urdf_string(msg.data))
        except ValueError as exc:
            self.diag.report(WARN, "rejected robot description", str(exc))
            return
        self.order, self.order_key = None, None
        self.last_ns = None
        fixed = self.kinematics.static()
        if fixed:  # (tf2 ignores the stamp of a static transform: 0 keeps the bag the same every run)
            self.pub_static.publish(to_msg(fixed, Time()))
        self.get_logger().info(f"{len(self.kinematics.moving_joints)} moving and {len(fixed)} fixed joints "
                               f"at {self.p['publish_rate_hz']:g} Hz")
        early, self.early = self.early, []
        for m in early:
            self.on_state(m)

    def on_state_cdr(self, data: bytes) -> None:
        """A serialized JointState: its header stamp is the first field after the 4-byte CDR encapsulation
        (int32 sec, uint32 nanosec); decoded whole only when due."""
        if self.kinematics is not None and self.last_ns is not None and len(data) >= 12:
            sec, nanosec = _STAMP.unpack_from(data, 4) if data[1] == 1 else _STAMP_BE.unpack_from(data, 4)
            if 0 <= sec * 1_000_000_000 + nanosec - self.last_ns < self.period_ns:
                return
        if self.manager is not None:
            if self._due is None:     # the first due state is the one published (as unmanaged)
                self._due = data
            return
        self.on_state(deserialize_message(data, JointState))

    def publish_due(self) -> None:
        """Managed (the loop's idle work): the due state's transforms."""
        data, self._due = self._due, None
        if data is not None:
            with self.manager.lock:
                self.on_state(deserialize_message(data, JointState))

    def on_state(self, msg: JointState) -> None:
        if self.kinematics is None:
            self.early.append(msg)
            del self.early[:-LOOP_DEPTH]
            return
        t_ns = stamp_to_ns(msg.header.stamp)
        if self.last_ns is not None and 0 <= t_ns - self.last_ns < self.period_ns:
            return  # (a stamp before the last one - a bag played again, a reset clock - starts afresh)
        names = self.kinematics.robot.joint_names
        key = tuple(msg.name)
        if key != self.order_key:
            if sorted(key) != sorted(names) or len(set(key)) != len(key):
                self.diag.report(WARN, "rejected joint state", f"joints {list(msg.name)} do not match the "
                                 f"robot's {names}", stamp=msg.header.stamp)
                return
            self.order_key, self.order = key, [key.index(n) for n in names]
        q = [msg.position[i] for i in self.order] if len(msg.position) == len(names) else None
        if q is None or not all(map(math.isfinite, q)):
            self.diag.report(WARN, "rejected joint state", "positions missing or not finite",
                             stamp=msg.header.stamp)
            return
        self.last_ns = t_ns
        transforms = self.kinematics.moving(q)
        if self.gate_open:   # the CDR from a layout: no message object, no rclpy serialization
            self.pub.publish_cdr(self.tf_cdr(transforms, t_ns), t_ns)
        else:
            self.held.append(to_msg(transforms, msg.header.stamp))
            del self.held[:-LOOP_DEPTH]  # bounded while nobody listens

    def tf_cdr(self, transforms: list[Transform], t_ns: int) -> bytes:
        """/tf's CDR for `transforms` stamped `t_ns` (the layout made once for their frames)."""
        frames = tuple((t.parent, t.child) for t in transforms)
        if frames != self._tf_frames:
            self._tf_frames, self._tf_layout = frames, cdr_layout.tf_message(frames)
        sec, nsec = cdr_layout.stamp_parts(t_ns)
        return self._tf_layout.pack(*[v for t in transforms for v in (sec, nsec, *t.translation, *t.rotation)])


NODE_CLASS = RobotStateBroadcasterNode


def main(args: list[str] | None = None) -> int:
    return run_node(RobotStateBroadcasterNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
