"""The interpolator node, launch-free: the zhang2011 foot circle as a
reference stream one step ahead of the plant, out-of-reach circles, and the
maximum step per period."""
from __future__ import annotations

import numpy as np
import pytest
from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from node_harness import LEG_URDF, params
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectoryPoint

from rehab_contracts.qos import DIAGNOSTICS_QOS, LATCHED_QOS, LOOP_QOS
from rehab_contracts.stamps import ns_to_stamp
from rehab_contracts.topics import DIAGNOSTICS, JOINT_STATES, REFERENCE, ROBOT_DESCRIPTION
from rehab_contracts.topics import PLAN as PLAN_TOPIC
from rehab_control.core.circle_trajectory import FootCircle
from rehab_control.interpolator_node import InterpolatorNode
from rehab_msgs.msg import ExercisePlan, Reference

NAMES = ["hip_flexion", "knee_flexion"]


class Rig:
    """Plays the plant (URDF, joint states) and the controller (listens)."""

    def __init__(self, harness, urdf: bool = True, **overrides) -> None:
        self.harness = harness
        n = self.io = harness.helper("interpolator_probe")
        self.refs: list[Reference] = []
        self.diags: list[DiagnosticStatus] = []
        self.pub_urdf = n.create_publisher(String, ROBOT_DESCRIPTION, LATCHED_QOS)
        self.pub_state = n.create_publisher(JointState, JOINT_STATES, LOOP_QOS)
        n.create_subscription(Reference, REFERENCE, self.refs.append, LOOP_QOS)
        diag_sub = n.create_subscription(DiagnosticArray, DIAGNOSTICS, lambda m: self.diags.extend(m.status),
                                         DIAGNOSTICS_QOS)
        self.node = harness.add(InterpolatorNode(parameter_overrides=params(**overrides)))
        # wait_subscribers=1 (the default): the gate opens once this probe listens.
        assert harness.spin_until(lambda: self.pub_state.get_subscription_count() >= 1
                                  and diag_sub.get_publisher_count() >= 1 and self.node.gate_open)
        if urdf:
            self.send_urdf()

    def send_urdf(self) -> None:
        self.pub_urdf.publish(String(data=LEG_URDF.read_text()))

    def state(self, k: int) -> None:
        m = JointState(name=list(NAMES), position=[0.49, -0.99], velocity=[0.0, 0.0], effort=[0.0, 0.0])
        m.header.stamp = ns_to_stamp(k * 1_000_000)
        self.pub_state.publish(m)

    def wait_refs(self, n: int) -> list[Reference]:
        assert self.harness.spin_until(lambda: len(self.refs) >= n, timeout=5.0), \
            f"got {len(self.refs)} references, expected {n}"
        self.harness.spin_for(0.03)  # and nothing more
        return self.refs

    def diag(self, what: str) -> list[DiagnosticStatus]:
        return [d for d in self.diags if d.name == f"interpolator: {what}"]


def assert_circle(ref: Reference, k: int) -> None:
    q, qd, qdd = FootCircle().sample(k * 1e-3)
    assert ref.step == k
    assert ref.header.stamp == ns_to_stamp(k * 1_000_000)
    assert list(ref.name) == NAMES
    assert ref.method == Reference.METHOD_ANALYTIC
    np.testing.assert_allclose(ref.position, q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ref.velocity, qd, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ref.acceleration, qdd, rtol=0, atol=1e-12)


def test_reference_stream_runs_one_step_ahead(harness):
    rig = Rig(harness, urdf=False)
    rig.state(10)  # before the robot description: kept, answered once it arrives
    harness.spin_for(0.1)
    assert not rig.refs
    rig.send_urdf()
    refs = rig.wait_refs(2)
    assert [r.step for r in refs] == [10, 11]  # the first state also gets its own step
    for k in (11, 12, 13):
        rig.state(k)
        rig.wait_refs(len(rig.refs) + 1)
    assert [r.step for r in rig.refs] == [10, 11, 12, 13, 14]
    for r in rig.refs:
        assert_circle(r, r.step)
    assert not rig.diags


def test_reference_follows_the_circle_later_in_the_period(harness):
    rig = Rig(harness)
    rig.state(1500)
    refs = rig.wait_refs(2)
    assert [r.step for r in refs] == [1500, 1501]
    for r in refs:
        assert_circle(r, r.step)
    # Not the start of the circle: the check above would catch a wrong time base.
    assert np.max(np.abs(np.subtract(refs[0].position, FootCircle().sample(0.0)[0]))) > 0.1


@pytest.mark.parametrize("overrides", [dict(circle_radius=0.3), dict(circle_center_x=0.9),
                                       dict(circle_center_x=-2.0, circle_radius=0.5)])
def test_circle_out_of_reach_is_rejected(harness, overrides):
    rig = Rig(harness, **overrides)
    assert harness.spin_until(lambda: rig.diag("rejected configuration"))
    d = rig.diag("rejected configuration")[0]
    assert d.level == DiagnosticStatus.ERROR and "out of reach" in d.message
    for k in range(5):
        rig.state(k)
    harness.spin_for(0.15)  # a crash in a callback would raise out of the executor here
    assert not rig.refs


def test_circle_leaving_the_workspace_midway_publishes_nothing(harness):
    # Reachable at t = 0 (the foot at x = 0.195 m), but at t = 2 s the foot
    # passes 5 mm from the hip, inside the 10 mm hole of the workspace.
    rig = Rig(harness, circle_center_x=0.1, circle_radius=0.095)
    harness.spin_for(0.05)
    assert not rig.diag("rejected configuration")
    rig.state(2000)
    assert harness.spin_until(lambda: rig.diag("reference"))
    d = rig.diag("reference")[0]
    assert d.level == DiagnosticStatus.ERROR and "out of reach" in d.message
    harness.spin_for(0.1)
    assert not rig.refs
    assert len(rig.diag("reference")) == 2  # steps 2000 and 2001, both out of reach
    # The node is still alive: once the circle is back in reach (after
    # t = 2.057 s) the stream starts, the first state with its own step too.
    rig.state(2100)
    refs = rig.wait_refs(2)
    assert [r.step for r in refs] == [2100, 2101]
    q = FootCircle(center_x=0.1, radius=0.095).sample(2.1)[0]
    assert refs[0].position[0] == pytest.approx(q[0], abs=1e-12)
    # The knee would fold past its URDF limit there: held at the limit.
    assert q[1] < -2.618 and refs[0].position[1] == -2.618
    assert harness.spin_until(lambda: rig.diag("reference clamped"))


def test_reference_is_clamped_to_the_maximum_step(harness):
    vmax = 0.01  # [rad/s]: 1e-5 rad per 1 ms period, the circle's hip moves 2e-4
    rig = Rig(harness, max_velocity=[vmax])
    for k in range(20):
        rig.state(k)
    refs = rig.wait_refs(21)
    assert [r.step for r in refs] == list(range(21))
    q = np.array([r.position for r in refs])
    step = np.abs(np.diff(q, axis=0))
    assert np.all(step <= vmax * 1e-3 + 1e-15), step.max()
    # It was really clamped: the unclamped circle moves much more per step.
    free = np.array([FootCircle().sample(k * 1e-3)[0] for k in range(21)])
    assert np.max(np.abs(np.diff(free, axis=0))) > 10 * vmax * 1e-3
    np.testing.assert_allclose(step[:, 0], vmax * 1e-3, rtol=1e-9)  # the hip moves at the ceiling
    assert all(r.velocity[0] == 0.0 and r.acceleration[0] == 0.0 for r in refs[1:])
    assert_circle(refs[0], 0)  # the first sample has nothing to step from
    assert harness.spin_until(lambda: rig.diag("reference clamped"))
    d = rig.diag("reference clamped")
    assert d[0].level == DiagnosticStatus.WARN
    assert rig.node.stream.guard.clamps == 20
    assert len(d) == 1  # every clamp is counted, the first one reported (then every 1000th)


def test_reference_inside_the_limits_is_not_clamped(harness):
    rig = Rig(harness, max_velocity=[3.0, 3.0])
    for k in range(5):
        rig.state(k)
    for r in rig.wait_refs(6):
        assert_circle(r, r.step)
    assert not rig.diag("reference clamped")
    assert rig.node.stream.guard.clamps == 0


def test_unknown_end_frame_is_rejected(harness):
    rig = Rig(harness, end_frame="toe")
    assert harness.spin_until(lambda: rig.diag("rejected configuration"))
    d = rig.diag("rejected configuration")[0]
    assert d.level == DiagnosticStatus.ERROR and "toe" in d.message
    rig.state(0)
    harness.spin_for(0.1)
    assert not rig.refs


PLAN = dict(source="plan", method="lspb", plan_positions=[0.49, -0.99, 0.6, -0.9, 0.49, -0.99],
            plan_times_s=[0.0, 2.0, 4.0])


def plan_msg(times: list[float], positions: list[list[float]], repetitions: int = 1) -> ExercisePlan:
    m = ExercisePlan(plan_id="huge", method="linear", joint_names=list(NAMES), repetitions=repetitions)
    for q, t in zip(positions, times, strict=True):
        m.waypoints.append(JointTrajectoryPoint(positions=q, time_from_start=Duration(
            sec=int(t), nanosec=int(round((t - int(t)) * 1e9)))))
    return m


@pytest.mark.parametrize("msg, reason", [
    (plan_msg([0.0, 2e9], [[0.49, -0.99], [0.6, -0.9]]), "longer than"),          # was a 14.6 TiB array
    (plan_msg([0.0, 2.0, 4.0], [[0.49, -0.99], [0.6, -0.9], [0.49, -0.99]], repetitions=4_000_000), "longer than"),
    (plan_msg([0.0, 2.0], [[0.49, -0.99], [0.6, 0.5]]), "unreachable"),            # knee beyond its limit
])
def test_an_unbounded_or_unreachable_plan_is_rejected_and_the_stream_goes_on(harness, msg, reason):
    rig = Rig(harness, **PLAN)
    pub = rig.io.create_publisher(ExercisePlan, PLAN_TOPIC, LATCHED_QOS)
    assert harness.spin_until(lambda: rig.node.stream is not None)
    rig.state(0)
    rig.wait_refs(2)
    pub.publish(msg)
    assert harness.spin_until(lambda: rig.diag("rejected plan"), timeout=10.0)
    d = rig.diag("rejected plan")[0]
    assert d.level == DiagnosticStatus.WARN and reason in d.message, d.message
    for k in range(1, 6):
        rig.state(k)
    refs = rig.wait_refs(7)
    assert all(r.plan_id == "plan_lspb" for r in refs)    # the parameter plan goes on


def test_the_sine_holds_the_other_joints_at_the_first_measured_pose(harness):
    rig = Rig(harness, source="sine", sine_joint=0, sine_offset_rad=0.49, sine_amplitude_rad=0.1)
    for k in range(5):
        rig.state(k)            # the leg stands at (0.49, -0.99)
    refs = rig.wait_refs(6)
    assert all(r.position[1] == pytest.approx(-0.99, abs=1e-12) for r in refs)
    assert refs[0].position[0] == pytest.approx(0.49, abs=1e-12)


def test_parameters_set_at_run_time_are_checked_then_refused(harness):
    """The interpolator reads its parameters when it starts: a bad value is
    refused with what is wrong with it, a good one with the restart it needs;
    the stream goes on unchanged."""
    rig = Rig(harness)
    bad = rig.node.set_parameters([Parameter("circle_radius", value=float("nan"))])[0]
    assert not bad.successful and "circle_radius" in bad.reason and "finite" in bad.reason
    later = rig.node.set_parameters([Parameter("circle_radius", value=0.05)])[0]
    assert not later.successful and "restart" in later.reason
    assert rig.node.get_parameter("circle_radius").value == 0.1
    rig.state(0)
    assert_circle(rig.wait_refs(2)[1], 1)
