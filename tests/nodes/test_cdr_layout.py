"""The loop topics' fixed CDR layouts give the bytes rclpy's serializer
gives for the same message, canonicalised as the recorder writes them."""
from __future__ import annotations

import math

import pytest
from geometry_msgs.msg import WrenchStamped
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from rehab_bag.cdr_canonical import canonical_function
from rehab_bag.typestore import rehab_typestore
from rehab_contracts import cdr_layout
from rehab_msgs.msg import EffortCommand, InteractionState, PstilState, Reference, SafetyStatus

NAMES = ["hip_flexion", "knee_flexion", "ankle"]
NS = 12_345_000_001
SEC, NSEC = cdr_layout.stamp_parts(NS)
Q = [0.1, -2.5e-7, math.pi]
V = [1.0, 2.0, -3.0]
E = [4.5, -0.25, 1e300]


def _canon(msg, typename: str) -> bytes:
    return canonical_function(rehab_typestore(), typename)(serialize_message(msg))


def _stamped(msg):
    msg.header.stamp.sec, msg.header.stamp.nanosec = SEC, NSEC
    return msg


def test_joint_state_full_and_effort_only():
    msg = _stamped(JointState(name=NAMES, position=Q, velocity=V, effort=E))
    data = cdr_layout.joint_state(NAMES).pack(SEC, NSEC, Q, V, E)
    assert data == _canon(msg, "sensor_msgs/msg/JointState")
    back = deserialize_message(data, JointState)
    assert list(back.position) == Q and list(back.name) == NAMES
    only = _stamped(JointState(name=NAMES, effort=E))
    assert cdr_layout.joint_state(NAMES, position=False, velocity=False).pack(SEC, NSEC, E) == \
        _canon(only, "sensor_msgs/msg/JointState")


@pytest.mark.parametrize("frame", ["", "foot", "thigh_sensor"])
def test_wrench(frame):
    msg = _stamped(WrenchStamped())
    msg.header.frame_id = frame
    msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z = 1.5, -2.0, 9.81
    data = cdr_layout.wrench_stamped(frame).pack(SEC, NSEC, 1.5, -2.0, 9.81, 0.0, 0.0, 0.0)
    assert data == _canon(msg, "geometry_msgs/msg/WrenchStamped")


def test_clock():
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = SEC, NSEC
    assert cdr_layout.clock().pack(SEC, NSEC) == _canon(msg, "rosgraph_msgs/msg/Clock")


@pytest.mark.parametrize("plan_id", ["", "pan2013_shoulder", "abc"])
def test_reference(plan_id):
    msg = _stamped(Reference(step=12345, name=NAMES, position=Q, velocity=V, acceleration=E, method=5,
                             plan_id=plan_id, repetition=7))
    data = cdr_layout.reference(NAMES, plan_id).pack(SEC, NSEC, 12345, Q, V, E, 5, 7)
    assert data == _canon(msg, "rehab_msgs/msg/Reference")


@pytest.mark.parametrize("law", ["pd", "computed_torque_rbf", "computed_torque_rbf:frozen"])
def test_effort_command(law):
    msg = _stamped(EffortCommand(step=99, name=NAMES, effort=E, law=law, commander="controller", claim=3))
    data = cdr_layout.effort_command(NAMES, law, "controller").pack(SEC, NSEC, 99, E, 3)
    assert data == _canon(msg, "rehab_msgs/msg/EffortCommand")


def test_interaction_and_pstil():
    msg = _stamped(InteractionState(step=5, name=NAMES, voluntary_torque=Q, robot_torque=V, static_force=2.0,
                                    measured_force=-1.0, mode=2))
    msg.voluntary_force.x, msg.voluntary_force.z = 0.5, -0.75
    data = cdr_layout.interaction_state(NAMES).pack(SEC, NSEC, 5, Q, V, 0.5, 0.0, -0.75, 2.0, -1.0, 2)
    assert data == _canon(msg, "rehab_msgs/msg/InteractionState")
    p = _stamped(PstilState(step=6, name=NAMES[:1], position_feature=[1.0], velocity_feature=[2.0],
                            error_range=[3.0], chi_p=[4.0], chi_v=[5.0], rho=[0.5], rho_max=0.5, level=1))
    data = cdr_layout.pstil_state(NAMES[:1]).pack(SEC, NSEC, 6, [1.0], [2.0], [3.0], [4.0], [5.0], [0.5], 0.5, 1)
    assert data == _canon(p, "rehab_msgs/msg/PstilState")


COUNTERS = ("step", "deadline_misses", "late_periods", "lockstep_timeouts", "rejected_commands", "rejected_invalid",
            "rejected_wrong_step", "rejected_foreign", "commander_faults")


@pytest.mark.parametrize(("state", "state_name", "reason", "commander", "saturated"), [
    (0, "OK", "", "controller", []),
    (1, "SAFE_HOLD", "watchdog: no valid command for 0.051 s", "", ["knee_flexion"]),
    (2, "ESTOP", "emergency stop by 'fault_agent': test — stop (ünïcode)", "controller", NAMES),
    (4, "FINISHED", "a", "ctl", ["x", "yy"]),
])
def test_safety_status(state, state_name, reason, commander, saturated):
    """Every alignment case the strings make (lengths 0-3 mod 4, UTF-8) and
    counters at both ends of uint64."""
    counters = [7, 0, 3, 2**64 - 1, 12, 1, 5, 6, 2]
    msg = _stamped(SafetyStatus(source="plant", state=state, state_name=state_name, stop_category=1, reason=reason,
                                latched=state != 0, commander=commander, saturations=99,
                                saturated_joints=saturated))
    for name, value in zip(COUNTERS, counters, strict=True):
        setattr(msg, name, value)
    data = cdr_layout.safety_status("plant", state_name, reason, commander, saturated).pack(
        SEC, NSEC, state, 1, state != 0, *counters, 99)
    assert data == _canon(msg, "rehab_msgs/msg/SafetyStatus")
    back = deserialize_message(data, SafetyStatus)
    assert back.reason == reason and list(back.saturated_joints) == saturated and back.lockstep_timeouts == 2**64 - 1


def test_tf_message_of_the_robot_state_broadcaster():
    """/tf as the broadcaster packs it (frames of lengths 0-3 mod 4) equals
    rclpy's serialization of the message it used to build."""
    from tf2_msgs.msg import TFMessage

    from rehab_hw_sim.core.robot_state import Transform
    from rehab_hw_sim.robot_state_broadcaster_node import to_msg

    transforms = [Transform("base_link", "thigh", (0.0, 0.1, -0.25), (0.0, 0.0, 0.38268343, 0.92387953)),
                  Transform("thigh", "crus_link", (0.0, 0.0, -0.4), (0.0, 1.0, 0.0, 0.0)),
                  Transform("crus_link", "foot", (1e-9, -2.0, 3.5), (0.5, 0.5, 0.5, 0.5))]
    frames = [(t.parent, t.child) for t in transforms]
    values = [v for t in transforms for v in (SEC, NSEC, *t.translation, *t.rotation)]
    data = cdr_layout.tf_message(frames).pack(*values)
    msg = to_msg(transforms, _stamped(JointState()).header.stamp)
    assert data == _canon(msg, "tf2_msgs/msg/TFMessage")
    back = deserialize_message(data, TFMessage)
    assert [t.child_frame_id for t in back.transforms] == ["thigh", "crus_link", "foot"]
