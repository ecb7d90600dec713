"""interpolator: turns the exercise into a reference stream.

Its first source is the zhang2011 foot circle through inverse kinematics.
When it receives the joint state of step k it publishes the reference for
step k+1, so the reference is never on the critical path of a step (the very
first state also gets its own step's reference). Every reference is clamped
to the joint limits and to a maximum step per control period (pehlivan2013
eq. 11); every clamp is counted on /diagnostics.
"""
from __future__ import annotations

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from rehab_control import ros_interface as ri
from rehab_control.core.reference_stream import ReferenceStream, build_stream
from rehab_control.core.robot_model import RobotModel
from rehab_msgs.msg import Reference

P = ri.Param
PARAMETERS: list[ri.Param] = [
    P("source", "circle", "reference source", choices=("circle",)),
    P("rate_hz", 1000.0, "plant rate [Hz]", 10.0, 10000.0),
    P("circle_center_x", 0.63, "foot circle centre, horizontal [m] (zhang2011: 0.63)", -5.0, 5.0),
    P("circle_center_y", 0.0, "foot circle centre, vertical [m] (zhang2011: 0; the paper misprints 0.63)",
      -5.0, 5.0),
    P("circle_radius", 0.1, "foot circle radius [m] (zhang2011: 0.1)", 0.0, 5.0),
    P("circle_period_s", 4.0, "foot circle period [s] (zhang2011: 4)", 0.01, 1000.0),
    P("end_frame", "foot", "URDF frame that follows the circle"),
    P("max_velocity", [0.0], "maximum reference speed per joint [rad/s] = max step per period * rate "
      "(pehlivan2013 eq. 11); [0] = the URDF's velocity limits"),
    P("limit_margin_rad", 0.0, "keep references this far inside the joint limits [rad]", 0.0, 1.0),
    P("wait_subscribers", 1, "hold the first reference until /rehab/reference has this many matched "
      "subscribers (controller, plant, recorder)", 0, 100),
]


class InterpolatorNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__("interpolator", **kwargs)
        self.diag = ri.Diagnostics(self, hardware_id="rehab_control")
        self.p = ri.declare_parameters(self, PARAMETERS)
        self.rate_hz = float(self.p["rate_hz"])
        self.dt = ri.period_ns(self.rate_hz) * 1e-9
        self.model: RobotModel | None = None
        self.stream: ReferenceStream | None = None
        self.pending: list[JointState] = []
        self.published_up_to = -1
        self.gate_open = self.p["wait_subscribers"] == 0
        self.pub = self.create_publisher(Reference, ri.REFERENCE, ri.LOOP_QOS)
        self.create_subscription(String, ri.ROBOT_DESCRIPTION, self.on_description, ri.LATCHED_QOS)
        self.create_subscription(JointState, ri.JOINT_STATES, self.on_state, ri.LOOP_QOS)
        if not self.gate_open:
            self.gate_timer = self.create_timer(0.01, self.check_gate, clock=ri.WALL_CLOCK)

    def check_gate(self) -> None:
        if self.pub.get_subscription_count() >= self.p["wait_subscribers"]:
            self.gate_open = True
            self.destroy_timer(self.gate_timer)
            self.flush_pending()

    def flush_pending(self) -> None:
        if self.model is None or not self.gate_open:
            return
        pending, self.pending = self.pending, []
        for js in pending:
            self.on_state(js)

    def on_description(self, msg: String) -> None:
        try:
            model = RobotModel.from_urdf_string(msg.data)
            stream = build_stream(model, self.p, self.dt)
        except Exception as exc:  # noqa: BLE001 - a bad description is rejected, not fatal
            self.diag.report(ri.ERROR, "rejected configuration", str(exc))
            return
        self.model, self.stream = model, stream
        self.flush_pending()

    def on_state(self, msg: JointState) -> None:
        if self.model is None or not self.gate_open:
            self.pending = [msg]  # only the newest state matters; memory stays bounded
            return
        k = ri.step_of(msg.header.stamp, self.rate_hz)
        q_actual = None
        if list(msg.name) == self.model.joint_names and len(msg.position) == self.model.nq:
            q_actual = np.asarray(msg.position, dtype=float)
        if self.published_up_to < k:
            self.publish(k, q_actual)
        self.publish(k + 1, q_actual)

    def publish(self, k: int, q_actual: np.ndarray | None = None) -> None:
        try:
            r = self.stream.sample(k, q_actual)
        except ValueError as exc:
            self.diag.report(ri.ERROR, "reference", f"cannot sample the reference of step {k}: {exc}")
            return
        stamp = ri.ns_to_stamp(k * ri.period_ns(self.rate_hz))
        if r.clamped:
            n = self.stream.guard.clamps
            if n == 1 or n % 1000 == 0:
                self.diag.report(ri.WARN, "reference clamped",
                                 f"reference for step {k} clamped to the joint limits / max step ({n} so far)",
                                 stamp=stamp, values={"clamps": n}, log=n == 1)
        msg = Reference()
        msg.header.stamp = stamp
        msg.step = k
        msg.name = self.model.joint_names
        msg.position = r.q.tolist()
        msg.velocity = r.qd.tolist()
        msg.acceleration = r.qdd.tolist()
        msg.method = r.method
        msg.plan_id = self.stream.plan_id
        self.pub.publish(msg)
        self.published_up_to = max(self.published_up_to, k)


def main(args: list[str] | None = None) -> int:
    return ri.run_node(InterpolatorNode, args)

if __name__ == "__main__":
    raise SystemExit(main())
