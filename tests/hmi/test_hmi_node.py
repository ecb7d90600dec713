"""The hmi node, launch-free: from the profile and the exercise it publishes
the mode and the plan, tares the sensors, answers each state with the next
reference, switches modes by the rules, refuses what the rules refuse, and
lets only the therapist's side reset a stop."""
from __future__ import annotations

import math

from geometry_msgs.msg import WrenchStamped
from hmi_helpers import params
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger

from rehab_contracts.qos import LATCHED_QOS, LOOP_QOS, SAFETY_QOS
from rehab_contracts.stamps import ns_to_stamp
from rehab_contracts.topics import (
    ESTOP_SERVICE,
    HMI_ESTOP_SERVICE,
    HMI_RESET_SERVICE,
    JOINT_STATES,
    MODE,
    PLAN,
    REFERENCE,
    ROBOT_DESCRIPTION,
    SAFETY,
    TARE_SERVICE,
    WRENCH_PREFIX,
)
from rehab_hmi.core.rules import JOINTS
from rehab_hmi.hmi_node import HmiNode
from rehab_hw_sim.core.physiotherobot import physiotherobot_urdf
from rehab_msgs.msg import ControlMode, ExercisePlan, Reference, SafetyStatus
from rehab_msgs.srv import StopReset

URDF = physiotherobot_urdf(80, 1.8, None, 0.55, split=True)
D = math.pi / 180
PATIENT = dict(patient_id="S2", mass_kg=80.0, height_m=1.8, age_years=23.0, calf_length_m=0.55)


class Graph:
    """A stand-in plant: URDF, tare service, joint states and both wrenches."""

    def __init__(self, harness) -> None:
        self.h = harness
        self.node = harness.helper("fake_plant")
        self.tares = 0
        self.estops: list[str] = []
        lat = self.node.create_publisher(String, ROBOT_DESCRIPTION, LATCHED_QOS)
        lat.publish(String(data=URDF))
        self.pub_js = self.node.create_publisher(JointState, JOINT_STATES, LOOP_QOS)
        self.pub_w = {s: self.node.create_publisher(WrenchStamped, WRENCH_PREFIX + s, LOOP_QOS)
                      for s in ("thigh", "calf")}
        self.node.create_service(Trigger, TARE_SERVICE, self.on_tare)
        self.node.create_service(StopReset, ESTOP_SERVICE, self.on_estop)
        self.modes: list[ControlMode] = []
        self.plans: list[ExercisePlan] = []
        self.refs: dict[int, Reference] = {}
        self.safety: list[SafetyStatus] = []
        self.node.create_subscription(ControlMode, MODE, self.modes.append, LATCHED_QOS)
        self.node.create_subscription(ExercisePlan, PLAN, self.plans.append, LATCHED_QOS)
        self.node.create_subscription(Reference, REFERENCE, lambda m: self.refs.__setitem__(m.step, m), LOOP_QOS)
        self.node.create_subscription(SafetyStatus, SAFETY, self.safety.append, SAFETY_QOS)

    def on_tare(self, req, res):
        self.tares += 1
        res.success, res.message = True, "tared"
        return res

    def on_estop(self, req, res):
        self.estops.append(req.reason)
        res.success = True
        return res

    def send(self, k: int, q, v=(0.0, 0.0, 0.0), calf=(0.0, 0.0, 0.0), thigh=(0.0, 0.0, 0.0)) -> None:
        stamp = ns_to_stamp(k * 1_000_000)
        js = JointState(name=list(JOINTS), position=[float(x) for x in q], velocity=[float(x) for x in v],
                        effort=[0.0] * 3)
        js.header.stamp = stamp
        self.pub_js.publish(js)
        for s, f in (("thigh", thigh), ("calf", calf)):
            w = WrenchStamped()
            w.header.stamp = stamp
            w.wrench.force.x, w.wrench.force.y, w.wrench.force.z = (float(x) for x in f)
            self.pub_w[s].publish(w)


def start(harness, **kw):
    node = harness.add(HmiNode(parameter_overrides=params(wait_subscribers=0, **{**PATIENT, **kw})))
    g = Graph(harness)
    return node, g


def test_passive_publishes_mode_plan_and_answers_each_state(harness):
    node, g = start(harness, muscle_tone=0, exercise="passive", movement="knee_flexion", rom_deg=[20.0, 80.0],
                    speed_deg_s=20.0, repetitions=2)
    assert harness.spin_until(lambda: g.plans and g.tares == 1, 10)
    plan = g.plans[-1]
    assert plan.exercise == "passive" and plan.repetitions == 2
    k = JOINTS.index("knee_flexion")
    assert math.isclose(plan.rom_min[k], 20 * D) and math.isclose(plan.rom_max[k], 80 * D)
    assert len(plan.waypoints) == 5 and math.isclose(plan.waypoints[1].positions[k], 80 * D)
    assert math.isclose(plan.speed, 20 * D)
    q0 = [2 * D, 40 * D, 20 * D]
    assert harness.spin_until(lambda: node.tared, 5)
    for step in range(3):
        g.send(step, q0)
        assert harness.spin_until(lambda s=step: s + 1 in g.refs, 5), step
    assert 0 in g.refs
    mode = g.modes[-1]
    assert mode.law == "pid_gravity" and mode.exercise == "passive" and len(mode.kp) == 3
    r = g.refs[3]
    assert list(r.name) == list(JOINTS) and r.position[0] == 2 * D and r.position[1] == 40 * D
    assert 20 * D <= r.position[k] <= 20.01 * D and r.velocity[k] >= 0


def test_isometric_switches_to_the_load_at_the_limit(harness, tmp_path):
    from hmi_helpers import RULES

    fast = tmp_path / "fast.yaml"     # the rules with a 0.1 s load delay (the shipped 2 s takes 2000 states)
    fast.write_text(RULES.read_text().replace("load_delay_s: 2.0", "load_delay_s: 0.1"))
    node, g = start(harness, muscle_tone=4, exercise="isometric", rom_deg=[20.0, 57.6], load_kg=4.0, repetitions=1,
                    rules_file=str(fast))
    assert harness.spin_until(lambda: node.tared, 10)
    q = [2 * D, 40 * D, 57.6 * D]
    step = 0
    g.send(step, q)
    assert harness.spin_until(lambda: g.modes and step + 1 in g.refs, 5)
    first = g.modes[-1]
    assert first.law == "limb_impedance" and first.wrench_topic == "/rehab/wrench/calf"
    pv = dict(zip(first.parameter_names, first.parameter_values, strict=False))
    assert pv["li_load_torque"] == 0.0 and pv["li_joint"] == 2.0 and math.isclose(pv["li_rom_max"], 57.6 * D)
    # the limb is at the limit and still: 0.1 s later (simulated) the load comes on, not before
    for step in range(1, 99):
        g.send(step, q)
    assert harness.spin_until(lambda: 99 in g.refs, 5) and len(g.modes) == 1
    for step in range(99, 130):
        g.send(step, q)
    assert harness.spin_until(lambda: len(g.modes) >= 2, 5)
    pv = dict(zip(g.modes[-1].parameter_names, g.modes[-1].parameter_values, strict=False))
    assert math.isclose(pv["li_load_torque"], -4 * 9.81 * math.sin(57.6 * D) * 0.55, rel_tol=1e-9)


def test_a_refused_exercise_is_reported_and_nothing_runs(harness):
    node, g = start(harness, muscle_tone=4, exercise="isometric", movement="hip_flexion", load_kg=4.0)
    assert harness.spin_until(lambda: any(s.source == "hmi" for s in g.safety), 10)
    s = [s for s in g.safety if s.source == "hmi"][-1]
    assert s.state == SafetyStatus.STATE_STOPPED and "knee only" in s.reason
    assert node.refused and not g.plans and not g.modes


def test_only_the_therapist_resets_and_the_button_brakes(harness):
    node, g = start(harness, muscle_tone=0, exercise="passive", rom_deg=[20.0, 80.0], repetitions=1)
    assert harness.spin_until(lambda: node.tared, 10)
    g.send(0, [2 * D, 40 * D, 20 * D])
    assert harness.spin_until(lambda: 1 in g.refs, 5)
    cli = g.node.create_client(StopReset, HMI_ESTOP_SERVICE)
    reset = g.node.create_client(StopReset, HMI_RESET_SERVICE)
    assert cli.wait_for_service(5) and reset.wait_for_service(5)

    def call(client, who, why=""):
        fut = client.call_async(StopReset.Request(requester=who, reason=why))
        assert harness.spin_until(fut.done, 5)
        return fut.result()

    assert call(cli, "therapist", "patient in pain").success
    assert harness.spin_until(lambda: g.estops, 5) and "patient in pain" in g.estops[0]
    assert node.session.supervisor.stop.category == 0
    r = call(reset, "patient")
    assert not r.success and "therapist" in r.message and node.session.supervisor.stopped
    r = call(reset, "cli:anna")
    assert r.success and not node.session.supervisor.stopped


def test_a_bad_rules_file_at_run_time_is_refused_and_the_rules_kept(harness, tmp_path):
    from rclpy.parameter import Parameter

    node, g = start(harness, muscle_tone=0)
    bad = tmp_path / "bad.yaml"
    from hmi_helpers import RULES
    bad.write_text(RULES.read_text().replace("study: akdogan2011", "study: zhang2011"))
    before = node.store.rules
    res = node.set_parameters([Parameter("rules_file", value=str(bad))])[0]
    assert not res.successful and "bad.yaml" in res.reason and "akdogan2011" in res.reason
    assert node.store.rules is before


def test_start_exercise_service_accepts_or_refuses_with_the_reason(harness):
    from rehab_contracts.topics import START_SERVICE
    from rehab_msgs.msg import PatientProfile
    from rehab_msgs.srv import StartExercise

    node, g = start(harness, muscle_tone=0)
    assert harness.spin_until(lambda: node.model is not None, 10)
    cli = g.node.create_client(StartExercise, START_SERVICE)
    assert cli.wait_for_service(5)

    def call(tone, exercise, **kw):
        req = StartExercise.Request(patient=PatientProfile(patient_id="Q1", mass_kg=70.0, height_m=1.7, age_years=40.0,
                                                           side="left", muscle_tone=tone), exercise=exercise, **kw)
        fut = cli.call_async(req)
        assert harness.spin_until(fut.done, 5)
        return fut.result()

    before = dict(node.p)
    for bad in ({"speed_deg_s": math.nan}, {"repetitions": 4000}, {"rom_deg": [10.0, math.inf]}):
        r = call(0, "passive", **bad)      # outside its declaration: refused naming it, nothing changed
        assert not r.accepted and next(iter(bad)) in r.reason, r.reason
    assert node.p == before and node.spec is None and node.refused is None
    r = call(1, "isotonic", level="low")
    assert not r.accepted and "Table 1" in r.reason
    assert node.refused is None     # a refused request does not end the node
    r = call(0, "passive", rom_deg=[10.0, 50.0], speed_deg_s=15.0, repetitions=1)
    assert r.accepted, r.reason
    assert harness.spin_until(lambda: g.plans, 5) and g.plans[-1].plan_id.startswith("Q1:passive")
    r = call(0, "passive")
    assert not r.accepted and "running" in r.reason
