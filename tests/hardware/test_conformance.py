"""Conformance of a hardware component to the plant's contract (docs/hardware.md).

Parametrised by component spec: the simulation and a test driver always, and every
``package.module:Class`` in REHAB_HARDWARE (space separated; its YAML
configuration in REHAB_HARDWARE_CONFIG). The robot is REHAB_HARDWARE_ROBOT
(default the zhang2011 leg, the simulation's own configuration: the
default node set's plant parameters)."""
from __future__ import annotations

import os

import numpy as np
import pytest
from ros_harness import params

from rehab_contracts.hardware_interface import (
    HardwareFault,
    HardwareInterface,
    HardwareState,
    Lifecycle,
)
from rehab_contracts.robot_model import RobotModel
from rehab_hw_sim.core.plant_core import PlantCore, safety_layer_for
from rehab_hw_sim.core.robots import resolve_robot_urdf
from rehab_hw_sim.core.safety_layer import SafetyState
from rehab_hw_sim.core.simulation import PlantConfig
from rehab_hw_sim.hardware.loader import SIM, load_config, make_component
from rehab_hw_sim.plant_parameters import PARAMETERS
from rehab_tools.nodeset import load_nodeset

#: the simulation, a driver that is not a simulation of this project (rigid_driver.py), and any named
SPECS = [SIM, "rigid_driver:RigidArm", *os.environ.get("REHAB_HARDWARE", "").split()]
ROBOT = os.environ.get("REHAB_HARDWARE_ROBOT", "zhang2011_leg")
PERIOD = 0.001


def plant_parameters() -> dict:
    p = {q.name: q.default for q in PARAMETERS}
    p.update(load_nodeset("zhang2011").node("plant").parameters)
    p["robot"] = ROBOT
    return p


def model() -> RobotModel:
    return RobotModel.from_urdf_string(resolve_robot_urdf(ROBOT).read_text())


def config_for(spec: str) -> dict:
    return plant_parameters() if spec == SIM else load_config(os.environ.get("REHAB_HARDWARE_CONFIG", ""))


def build(spec: str):
    m = model()
    return m, make_component(spec, m, config_for(spec), PERIOD)


def core_for(spec: str) -> PlantCore:
    m, hw = build(spec)
    cfg = PlantConfig.from_params(plant_parameters(), m.nq, PERIOD)
    return PlantCore(hw, safety_layer_for(m, cfg), PERIOD)


@pytest.fixture(params=SPECS)
def spec(request) -> str:
    return request.param


def test_builds_by_the_convention_and_implements_the_interface(spec):
    m, hw = build(spec)
    assert isinstance(hw, HardwareInterface)
    assert list(hw.info.joint_names) == list(m.joint_names)
    assert len(hw.info.joint_kinds) == hw.info.n
    assert len(set(hw.info.force_sensors)) == len(hw.info.force_sensors)
    assert hw.lifecycle == Lifecycle.UNCONFIGURED


def test_lifecycle_transitions(spec):
    _, hw = build(spec)
    hw.on_configure()
    assert hw.lifecycle == Lifecycle.INACTIVE
    hw.on_activate()
    assert hw.lifecycle == Lifecycle.ACTIVE
    hw.on_deactivate()
    assert hw.lifecycle == Lifecycle.INACTIVE
    hw.on_error("conformance test")          # must not raise, from any state
    assert hw.lifecycle == Lifecycle.ERROR


def test_read_fills_the_state_in_place_with_finite_numbers(spec):
    _, hw = build(spec)
    hw.on_configure()
    hw.on_activate()
    state = HardwareState.for_info(hw.info)
    arrays = (state.position, state.velocity, state.effort, *state.forces.values())
    hw.read(0.0, PERIOD, state)
    assert all(a is b for a, b in zip(arrays, (state.position, state.velocity, state.effort,
                                                *state.forces.values()), strict=True))
    assert all(np.all(np.isfinite(a)) for a in arrays)
    assert state.position.shape == (hw.info.n,)
    assert all(f.shape == (3,) for f in state.forces.values())


def test_periods_under_the_safety_layer_stay_finite_and_hold(spec):
    core = core_for(spec)
    core.configure()
    core.activate()
    q0 = core.read().position.copy()
    for _ in range(200):
        core.step(None, None)             # no command: the safety layer's hold torque
    s = core.read()
    assert core.step_index == 200 and not core.faults
    assert np.all(np.isfinite(s.position)) and np.all(np.isfinite(s.velocity))
    assert np.max(np.abs(s.position - q0)) < 0.05     # held where it was (gravity compensated, stiff PD)
    # no valid command for watchdog_s: the watchdog latched the safe hold, for any component
    assert core.safety.state == SafetyState.SAFE_HOLD and "watchdog" in core.safety.reason


def test_a_fault_ends_in_the_safe_state_with_the_component_named(spec):
    core = core_for(spec)
    core.configure()
    core.activate()
    hw = core.hardware
    original = hw.read
    calls = {"n": 0}
    written = []

    def failing_read(t, period, state):
        calls["n"] += 1
        if calls["n"] == 5:
            raise HardwareFault("conformance bus", "no process data for 3 cycles", code=0x8130)
        original(t, period, state)

    write = hw.write

    def recording_write(t, period, command):
        written.append(bool(command.brakes))
        write(t, period, command)

    hw.read, hw.write = failing_read, recording_write
    for _ in range(10):
        core.step(np.zeros(core.info.n), None)
    assert core.safety.state == SafetyState.ESTOP
    assert "conformance bus" in core.safety.reason and "0x8130" in core.safety.reason
    assert core.faults and hw.lifecycle == Lifecycle.ERROR
    assert written[:4] == [False] * 4 and all(written[4:])      # brakes from the fault on
    hw.read = original
    assert core.reset() == "ESTOP"                               # reconfigured, re-activated, cleared
    assert hw.lifecycle == Lifecycle.ACTIVE and core.safety.state == SafetyState.OK


# ------------------------------------------------------------------ the plant node with the component
def test_the_plant_node_keeps_the_ros_contract(spec, harness):
    """Stamps k * period, /clock, the claim service, SafetyStatus: the plant
    node with this component, a probe commander holding the claim."""
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    from rehab_contracts.qos import LOOP_QOS, SAFETY_QOS
    from rehab_contracts.stamps import stamp_to_ns
    from rehab_contracts.topics import CLOCK, COMMAND, JOINT_STATES, SAFETY
    from rehab_hw_sim.plant_node import PlantNode
    from rehab_msgs.msg import EffortCommand, SafetyStatus

    p = {k: v for k, v in load_nodeset("zhang2011").node("plant").parameters.items()}
    p.update(hardware=spec, robot=ROBOT, wait_subscribers=1, start_grace_s=0.05, duration_s=0.3, patient_share=0.0,
             exit_when_finished=False)
    if spec != SIM:
        p["hardware_config"] = os.environ.get("REHAB_HARDWARE_CONFIG", "")
    plant = harness.add(PlantNode(parameter_overrides=params(**p)))
    probe = harness.helper("probe")
    got: dict[str, list] = {"state": [], "clock": [], "safety": []}
    pub = probe.create_publisher(EffortCommand, COMMAND, LOOP_QOS)
    claim = {}

    q0 = np.array(p["initial_positions"])

    def on_state(msg):
        got["state"].append(msg)
        if claim:   # hold the start position: gravity of the nominal model + PD
            q, v = np.array(msg.position), np.array(msg.velocity)
            tau = plant.sim.safety.gravity(q) + 200.0 * (q0 - q) - 20.0 * v
            pub.publish(EffortCommand(header=msg.header, step=stamp_to_ns(msg.header.stamp) // 1_000_000,
                                      name=list(msg.name), effort=tau.tolist(), law="probe",
                                      commander="probe", claim=claim["id"]))

    probe.create_subscription(JointState, JOINT_STATES, on_state, LOOP_QOS)
    probe.create_subscription(Clock, CLOCK, lambda m: got["clock"].append(m), LOOP_QOS)
    probe.create_subscription(SafetyStatus, SAFETY, lambda m: got["safety"].append(m), SAFETY_QOS)
    res = harness.claim("probe")
    assert res.granted and res.holder == "probe"
    claim["id"] = res.claim
    assert harness.spin_until(lambda: plant.finished, timeout=60)
    assert harness.spin_until(lambda: len(got["state"]) >= 301 and got["safety"][-1].state == SafetyState.FINISHED,
                              timeout=30), (len(got["state"]), [m.state for m in got["safety"]])
    stamps = [stamp_to_ns(m.header.stamp) for m in got["state"]]
    assert stamps == [k * 1_000_000 for k in range(len(stamps))] and len(stamps) == 301
    assert [stamp_to_ns(c.clock) for c in got["clock"]][:3] == [0, 10_000_000, 20_000_000]
    last = got["safety"][-1]
    assert last.source == plant.get_name() and last.commander == "probe"
    assert last.state == SafetyState.FINISHED and last.step == 300
    assert plant.gate.rejected_total == 0
