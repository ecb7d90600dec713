"""The pan2013 nodes launch-free: the interpolator's plan source (references,
bad plans rejected, the dynamic strategy waiting for the PSTIL of its step),
the PSTIL evaluator, and the plant's disturbance episodes on /diagnostics."""
from __future__ import annotations

import math

import numpy as np
import pytest
from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticArray
from pan2013_helpers import ARM_URDF, params
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectoryPoint

from rehab_contracts.codes import METHOD_CODES
from rehab_contracts.diagnostics import OK, WARN
from rehab_contracts.qos import DIAGNOSTICS_QOS, LATCHED_QOS, LOOP_QOS
from rehab_contracts.stamps import ns_to_stamp, step_of
from rehab_contracts.topics import COMMAND, DIAGNOSTICS, JOINT_STATES, PSTIL, REFERENCE, ROBOT_DESCRIPTION
from rehab_contracts.topics import PLAN as PLAN_TOPIC
from rehab_control.core.interpolation.plan import make_plan
from rehab_control.core.interpolation.plan_stream import PlanSettings, PlanStream
from rehab_control.core.pstil.evaluator import PstilEvaluator, PstilSettings
from rehab_control.core.reference_guard import ReferenceGuard
from rehab_control.interpolator_node import InterpolatorNode
from rehab_control.pstil_evaluator_node import PstilEvaluatorNode
from rehab_msgs.msg import EffortCommand, ExercisePlan, PstilState, Reference

J = ["wam_j3"]
PLAN = dict(source="plan", method="lspb", plan_positions=[-0.45, 0.45, -0.45], plan_times_s=[0.0, 2.0, 4.0],
            plan_blend_time_s=0.4)


class Rig:
    """Plays the plant (URDF, joint states) and the evaluator/controller (listens, publishes PSTIL)."""

    def __init__(self, harness, **overrides) -> None:
        self.harness = harness
        n = harness.helper("pan2013_probe")
        self.refs: list[Reference] = []
        self.pstil: list[PstilState] = []
        self.diags = []
        self.pub_urdf = n.create_publisher(String, ROBOT_DESCRIPTION, LATCHED_QOS)
        self.pub_state = n.create_publisher(JointState, JOINT_STATES, LOOP_QOS)
        self.pub_ref = n.create_publisher(Reference, REFERENCE, LOOP_QOS)
        self.pub_pstil = n.create_publisher(PstilState, PSTIL, LOOP_QOS)
        self.pub_plan = n.create_publisher(ExercisePlan, PLAN_TOPIC, LATCHED_QOS)
        n.create_subscription(Reference, REFERENCE, self.refs.append, LOOP_QOS)
        n.create_subscription(PstilState, PSTIL, self.pstil.append, LOOP_QOS)
        self.diag_sub = n.create_subscription(DiagnosticArray, DIAGNOSTICS,
                                              lambda m: self.diags.extend(m.status), DIAGNOSTICS_QOS)
        self.node = None

    def interpolator(self, **overrides):
        self.node = self.harness.add(InterpolatorNode(parameter_overrides=params(**{**PLAN, **overrides})))
        assert self.harness.spin_until(lambda: self.pub_state.get_subscription_count() >= 1
                                       and self.diag_sub.get_publisher_count() >= 1 and self.node.gate_open)
        self.pub_urdf.publish(String(data=ARM_URDF.read_text()))
        assert self.harness.spin_until(lambda: self.node.stream is not None)
        return self.node

    def state(self, k: int, q: float = -0.45, v: float = 0.0) -> None:
        m = JointState(name=list(J), position=[q], velocity=[v], effort=[0.0])
        m.header.stamp = ns_to_stamp(k * 1_000_000)
        self.pub_state.publish(m)

    def wait_refs(self, n: int, timeout: float = 5.0) -> list[Reference]:
        assert self.harness.spin_until(lambda: len(self.refs) >= n, timeout=timeout), \
            f"got {len(self.refs)} references, expected {n}"
        return self.refs

    def diag(self, what: str):
        return [d for d in self.diags if what in d.name]


def expected_stream(method="lspb") -> PlanStream:
    p = make_plan(J, J, [[-0.45], [0.45], [-0.45]], [0.0, 2.0, 4.0], method=method, blend_time_s=0.4)
    g = ReferenceGuard(np.array([-2.74]), np.array([2.74]), np.array([3.0e-3]))
    return PlanStream(p, g, 1e-3, PlanSettings())


def test_interpolator_streams_the_parameter_plan(harness):
    rig = Rig(harness)
    rig.interpolator()
    for k in range(30):
        rig.state(k)
        rig.wait_refs(k + 2)
    exp = expected_stream()
    for r in rig.refs[:31]:
        e = exp.sample(int(r.step))
        assert r.method == METHOD_CODES["lspb"] and r.plan_id == "plan_lspb"
        assert r.position[0] == pytest.approx(e.q[0], abs=1e-15) and r.velocity[0] == pytest.approx(e.qd[0])
    assert [r.step for r in rig.refs[:31]] == list(range(31))


def plan_msg(positions, times, method="linear", plan_id="p2"):
    m = ExercisePlan(plan_id=plan_id, method=method, joint_names=list(J), repetitions=1)
    for q, t in zip(positions, times, strict=False):
        m.waypoints.append(JointTrajectoryPoint(positions=[q], time_from_start=Duration(
            sec=int(t), nanosec=int(round((t - int(t)) * 1e9)))))
    return m


@pytest.mark.parametrize("positions, times, reason", [
    ([-0.45, math.nan, -0.45], [0.0, 1.0, 2.0], "NaN"),
    ([-0.45, 3.5, -0.45], [0.0, 1.0, 2.0], "unreachable"),
    ([-0.45, 0.2, -0.45], [0.0, 1.0, 1.0], "zero or negative duration"),
    ([-0.45, 0.2, -0.45], [0.0, 2.0, 1.5], "zero or negative duration"),
    ([-0.45, 0.45], [0.0, 0.05], "eq. 11"),
])
def test_bad_plans_are_rejected_and_the_last_safe_plan_goes_on(harness, positions, times, reason):
    rig = Rig(harness)
    rig.interpolator()
    rig.state(0)
    rig.wait_refs(2)
    rig.pub_plan.publish(plan_msg(positions, times))
    assert harness.spin_until(lambda: rig.diag("rejected plan"), timeout=5.0)
    d = rig.diag("rejected plan")[0]
    assert reason in d.message and d.level == WARN
    for k in range(1, 20):
        rig.state(k)
    rig.wait_refs(21)
    exp = expected_stream()
    assert all(r.plan_id == "plan_lspb" and r.position[0] == pytest.approx(exp.sample(int(r.step)).q[0])
               for r in rig.refs)


def test_a_good_plan_replaces_the_current_one(harness):
    rig = Rig(harness)
    rig.interpolator()
    rig.state(0)
    rig.wait_refs(2)
    rig.pub_plan.publish(plan_msg([-0.45, -0.15], [0.0, 3.0], method="linear", plan_id="new"))
    assert harness.spin_until(lambda: rig.diag("interpolator: plan"), timeout=5.0)
    for k in range(1, 10):
        rig.state(k)
    rig.wait_refs(11)
    last = rig.refs[-1]
    assert last.plan_id == "new" and last.method == METHOD_CODES["linear"]
    assert last.velocity[0] == pytest.approx(0.1)


def pstil(k: int, level: int) -> PstilState:
    m = PstilState(step=k, name=list(J), rho=[0.5], rho_max=0.5, level=level)
    m.header.stamp = ns_to_stamp(k * 1_000_000)
    return m


def test_dynamic_waits_for_the_pstil_of_its_step(harness):
    rig = Rig(harness)
    rig.interpolator(method="dynamic", pstil_timeout_s=30.0)
    rig.state(0)
    rig.wait_refs(2)                                  # references 0 and 1 need no PSTIL
    assert [r.method for r in rig.refs] == [METHOD_CODES["lspb"]] * 2
    rig.state(1)
    harness.spin_for(0.3)
    assert len(rig.refs) == 2                         # reference 2 waits for the PSTIL of step 1
    rig.pub_pstil.publish(pstil(2, 0))                # a later one does not release it
    harness.spin_for(0.2)
    assert len(rig.refs) == 2
    rig.pub_pstil.publish(pstil(1, 2))
    rig.wait_refs(3)
    assert rig.refs[2].step == 2 and rig.refs[2].method == METHOD_CODES["pulse_linear"]
    rig.state(2)                                      # PSTIL 2 is already there: at once
    rig.wait_refs(4)
    assert rig.refs[3].step == 3


def test_a_late_pstil_times_out_with_a_warning(harness):
    rig = Rig(harness)
    rig.interpolator(method="dynamic", pstil_timeout_s=0.2)
    rig.state(0)
    rig.wait_refs(2)
    rig.state(1)
    rig.wait_refs(3, timeout=3.0)
    assert harness.spin_until(lambda: rig.diag("late PSTIL"), timeout=2.0)
    assert rig.refs[2].method == METHOD_CODES["lspb"]


def test_evaluator_publishes_the_pstil_of_the_next_step(harness):
    rig = Rig(harness)
    settings = dict(chi_p_scale=400.0, chi_v_scale=20.0, rho_small=0.25, rho_large=0.45)
    node = harness.add(PstilEvaluatorNode(parameter_overrides=params(wait_subscribers=1, **settings)))
    assert harness.spin_until(lambda: node.gate_open and rig.pub_ref.get_subscription_count() >= 1)
    core = PstilEvaluator(1, PstilSettings(**settings))
    rng = np.random.default_rng(5)
    expected = []
    for k in range(15):
        q, v = float(rng.normal(0, 0.002)), float(rng.normal(0, 0.03))
        ref = Reference(step=k, name=list(J), position=[0.0], velocity=[0.0], acceleration=[0.0])
        ref.header.stamp = ns_to_stamp(k * 1_000_000)
        rig.pub_ref.publish(ref)
        rig.state(k, q, v)
        expected.append(core.update(k, np.array([q]), np.array([v])))
    assert harness.spin_until(lambda: len(rig.pstil) >= 15)
    assert [m.step for m in rig.pstil] == list(range(1, 16))
    for m, e in zip(rig.pstil, expected, strict=False):
        assert m.rho[0] == e.rho[0] and m.chi_p[0] == e.chi_p[0] and m.level == e.level
    assert rig.pstil[-1].rho_max > rig.pstil[0].rho_max


def test_evaluator_rejects_a_reference_for_other_joints(harness):
    rig = Rig(harness)
    harness.add(PstilEvaluatorNode(parameter_overrides=params(wait_subscribers=0)))
    harness.spin_for(0.3)
    rig.state(0)
    harness.spin_for(0.2)
    ref = Reference(step=0, name=["elbow"], position=[0.0], velocity=[0.0], acceleration=[0.0])
    rig.pub_ref.publish(ref)
    assert harness.spin_until(lambda: rig.diag("rejected reference"), timeout=5.0)
    assert not rig.pstil


def test_plant_publishes_its_disturbance_episodes(harness):
    from rehab_hw_sim.plant_node import PlantNode

    probe = harness.helper("plant_probe")
    diags, states = [], []
    pub = probe.create_publisher(EffortCommand, COMMAND, LOOP_QOS)

    def answer(s: JointState):
        states.append(s)
        pub.publish(EffortCommand(header=s.header, step=step_of(s.header.stamp, 1000.0), name=list(J),
                                  effort=[0.0], commander="plant_probe", claim=1))

    probe.create_subscription(JointState, JOINT_STATES, answer, LOOP_QOS)
    probe.create_subscription(DiagnosticArray, DIAGNOSTICS, lambda m: diags.extend(m.status), DIAGNOSTICS_QOS)
    harness.add(PlantNode(parameter_overrides=params(
        robot=str(ARM_URDF), initial_positions=[-0.45], effort_limits=[50.0], velocity_limits=[3.0],
        patient_share=0.0, pedal_frame="handle", force_sensor="contact", wrench_sensor="handle",
        disturbances="twitch 0.01 0.05 2.0; push 0.02 0.02 1.0", disturbance_scale=2.5, seed=4,
        start_grace_s=0.05, wait_subscribers=1, duration_s=0.05, exit_when_finished=False)))
    assert harness.claim("plant_probe").granted
    assert harness.spin_until(lambda: len([d for d in diags if d.name == "plant: disturbance episodes"]) >= 2)
    d = [d for d in diags if d.name == "plant: disturbance episodes"][-1]
    values = {kv.key: kv.value for kv in d.values}
    assert d.level == OK
    assert values["episodes"] == "2" and values["episode0.kind"] == "twitch" and values["episode1.kind"] == "push"
    assert float(values["episode0.size_nm"]) == pytest.approx(5.0) and values["scale"] == "2.5"
    assert float(values["episode1.start_s"]) == pytest.approx(0.02)
    assert len(states) >= 40
