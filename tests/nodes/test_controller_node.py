"""The controller node, launch-free: one command per step from state,
reference and pedal wrench; assist/resist; law switches by parameter and by
the mode topic; every bad input and the hold it falls back to."""
from __future__ import annotations

import math

import numpy as np
import pytest
from declared_values import refused_numbers
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from node_harness import LEG_URDF, params
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from rehab_contracts.params import params_of
from rehab_contracts.qos import DIAGNOSTICS_QOS, LATCHED_QOS, LOOP_QOS
from rehab_contracts.robot_model import RobotModel
from rehab_contracts.stamps import ns_to_stamp
from rehab_contracts.topics import (
    COMMAND,
    DIAGNOSTICS,
    INTERACTION,
    JOINT_STATES,
    MODE,
    REFERENCE,
    ROBOT_DESCRIPTION,
    WRENCH_PREFIX,
)
from rehab_contracts.zhang2011_model import static_pedal_force
from rehab_control.controller_node import ControllerNode
from rehab_control.core.laws import LAW_PARAMETERS, LAWS, ComputedTorqueLaw, LawInput, PDGravityLaw
from rehab_control.core.voluntary_estimator import estimate_voluntary_torque
from rehab_msgs.msg import ControlMode, EffortCommand, InteractionState, Reference

NAMES = ["hip_flexion", "knee_flexion"]
MODEL = RobotModel.from_urdf_file(LEG_URDF)
FS_ARGS = (0.42, 0.41, 15.2, 12.51, 9.81)  # a1, a2, m_t, m_c, g of zhang2011 eq. 6


def q_of(k: int) -> np.ndarray:
    return np.array([0.45 + 0.01 * k, -0.95 - 0.005 * k])


def v_of(k: int) -> np.ndarray:
    return np.array([0.2 - 0.01 * k, -0.1 + 0.003 * k])


def ref_of(k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return (np.array([0.48 + 0.002 * k, -0.99 + 0.001 * k]), np.array([0.21, -0.02 * k]),
            np.array([0.53, -1.07]))


def force_of(k: int, pressing_share: float = 0.5) -> np.ndarray:
    """A pedal force pressing with `pressing_share` of the static force Fs."""
    fs = static_pedal_force(q_of(k), *FS_ARGS)
    return np.array([3.0 + k, 0.0, -pressing_share * fs])


def expected_effort(k, law_cls=ComputedTorqueLaw, kp=16.0, kv=8.0, ref=None, force=None):
    """What the node must send, computed here from the core classes."""
    q, v = q_of(k), v_of(k)
    qd, vd, ad = ref_of(k) if ref is None else ref
    x = LawInput(t=k * 1e-3, q=q, v=v, qd=qd, vd=vd, ad=ad, dt=1e-3)
    tau = law_cls(MODEL, law_cls.Settings(kp=tuple(np.atleast_1d(kp)), kv=tuple(np.atleast_1d(kv)))).compute(x)
    if force is None:
        return tau
    tau_vol, _, _, _ = estimate_voluntary_torque(MODEL, "foot", q, force, 15.2, 12.51)
    return tau - tau_vol


def stamp(k: int):
    return ns_to_stamp(k * 1_000_000)


class Rig:
    """Plays the plant, the interpolator and the HMI around one controller."""

    def __init__(self, harness, urdf: bool = True, mode: ControlMode | None = None, command_sub=True,
                 **overrides) -> None:
        self.harness = harness
        self.io = harness.helper("controller_probe")
        n = self.io
        self.commands: list[EffortCommand] = []
        self.inter: list[InteractionState] = []
        self.diags: list[DiagnosticStatus] = []
        self.pub_urdf = n.create_publisher(String, ROBOT_DESCRIPTION, LATCHED_QOS)
        self.pub_mode = n.create_publisher(ControlMode, MODE, LATCHED_QOS)
        self.pub_state = n.create_publisher(JointState, JOINT_STATES, LOOP_QOS)
        self.pub_ref = n.create_publisher(Reference, REFERENCE, LOOP_QOS)
        self.pub_wrench = n.create_publisher(WrenchStamped, WRENCH_PREFIX + "pedal", LOOP_QOS)
        if command_sub:
            self.subscribe_commands()
        n.create_subscription(InteractionState, INTERACTION, self.inter.append, LOOP_QOS)
        diag_sub = n.create_subscription(DiagnosticArray, DIAGNOSTICS, lambda m: self.diags.extend(m.status),
                                         DIAGNOSTICS_QOS)
        if mode is not None:
            self.pub_mode.publish(mode)
        # Instant law switches unless a test asks for the bumpless blend.
        overrides = {"switch_blend_s": 0.0, **overrides}
        self.claims = harness.claim_server()
        self.node = harness.add(ControllerNode(parameter_overrides=params(**overrides)))
        loop_pubs = [self.pub_state, self.pub_ref] + ([self.pub_wrench] if self.node.wrench_sub else [])
        assert harness.spin_until(lambda: all(p.get_subscription_count() >= 1 for p in loop_pubs)
                                  and diag_sub.get_publisher_count() >= 1)
        if urdf:
            self.send_urdf()
        if command_sub:
            assert harness.spin_until(lambda: self.node.gate_open and (self.node.claim or not urdf))

    def subscribe_commands(self) -> None:
        self.io.create_subscription(EffortCommand, COMMAND, self.commands.append, LOOP_QOS)

    def send_urdf(self) -> None:
        self.pub_urdf.publish(String(data=LEG_URDF.read_text()))
        assert self.harness.spin_until(lambda: self.node.model is not None)

    # -- the three inputs of step k
    def state(self, k: int, names=NAMES) -> None:
        order = [NAMES.index(x) if x in NAMES else 0 for x in names]
        m = JointState(name=list(names), position=q_of(k)[order].tolist(), velocity=v_of(k)[order].tolist(),
                       effort=[0.0, 0.0])
        m.header.stamp = stamp(k)
        self.pub_state.publish(m)

    def ref(self, k: int, names=NAMES, position=None, velocity=None, acceleration=None) -> None:
        qd, vd, ad = ref_of(k)
        order = [NAMES.index(x) if x in NAMES else 0 for x in names]
        m = Reference(step=k, name=list(names), method=Reference.METHOD_ANALYTIC,
                      position=list(qd[order] if position is None else position),
                      velocity=list(vd[order] if velocity is None else velocity),
                      acceleration=list(ad[order] if acceleration is None else acceleration))
        m.header.stamp = stamp(k)
        self.pub_ref.publish(m)

    def wrench(self, k: int, force=None) -> np.ndarray:
        f = force_of(k) if force is None else np.asarray(force, dtype=float)
        m = WrenchStamped()
        m.header.stamp = stamp(k)
        m.header.frame_id = "foot"
        m.wrench.force.x, m.wrench.force.y, m.wrench.force.z = (float(x) for x in f)
        self.pub_wrench.publish(m)
        return f

    def step(self, k: int, **ref_kw) -> EffortCommand:
        """Send the three inputs of step k and return its command."""
        self.state(k)
        self.ref(k, **ref_kw)
        self.wrench(k)
        return self.command(k)

    def command(self, k: int) -> EffortCommand:
        assert self.harness.spin_until(lambda: any(c.step == k for c in self.commands), timeout=5.0), \
            f"no command for step {k}"
        return next(c for c in self.commands if c.step == k)

    def diag(self, what: str) -> list[DiagnosticStatus]:
        return [d for d in self.diags if what in d.name]

    def wait_diag(self, what: str) -> list[DiagnosticStatus]:
        """The diagnostics named `what`, once at least one came (topics are not ordered)."""
        assert self.harness.spin_until(lambda: self.diag(what), timeout=5.0), \
            f"no '{what}' diagnostic; got {[d.name for d in self.diags]}"
        self.harness.spin_for(0.02)  # and any duplicate
        return self.diag(what)


def assert_effort(cmd: EffortCommand, expected) -> None:
    np.testing.assert_allclose(cmd.effort, expected, rtol=0, atol=1e-9)


def test_command_answers_the_step(harness):
    rig = Rig(harness)
    for k in (0, 1, 2, 7):  # step 7 follows a gap, as after a dropped sample
        cmd = rig.step(k)
        assert cmd.step == k
        assert cmd.header.stamp == stamp(k)
        assert list(cmd.name) == NAMES
        assert cmd.law == "computed_torque"
        assert_effort(cmd, expected_effort(k, force=force_of(k)))
    # The voluntary estimate is really subtracted (it is not negligible here).
    assert np.max(np.abs(expected_effort(7, force=force_of(7)) - expected_effort(7))) > 0.5
    assert len(rig.commands) == 4
    assert not rig.diags


def test_joint_names_in_another_order(harness):
    rig = Rig(harness)
    rig.state(3, names=NAMES[::-1])
    rig.ref(3, names=NAMES[::-1])
    rig.wrench(3)
    cmd = rig.command(3)
    assert list(cmd.name) == NAMES
    assert_effort(cmd, expected_effort(3, force=force_of(3)))


@pytest.mark.parametrize("order", [("state", "ref", "wrench"), ("wrench", "ref", "state"),
                                   ("ref", "wrench", "state"), ("state", "wrench", "ref")])
def test_waits_for_all_three_inputs(harness, order):
    rig = Rig(harness)
    for i, what in enumerate(order):
        getattr(rig, what)(4)
        if i < 2:
            harness.spin_for(0.1)
            assert not rig.commands, f"published after only {order[:i + 1]}"
    cmd = rig.command(4)
    assert_effort(cmd, expected_effort(4, force=force_of(4)))
    harness.spin_for(0.05)
    assert len(rig.commands) == 1


def test_inputs_of_other_steps_do_not_complete_a_step(harness):
    rig = Rig(harness)
    rig.state(5)
    rig.ref(6)
    rig.wrench(5)
    harness.spin_for(0.15)
    assert not rig.commands
    rig.ref(5)
    assert rig.command(5).step == 5


def test_inputs_before_the_robot_description_are_answered_when_it_arrives(harness):
    rig = Rig(harness, urdf=False)
    rig.state(2)
    rig.ref(2)
    rig.wrench(2)
    harness.spin_for(0.1)
    assert not rig.commands
    rig.send_urdf()
    assert_effort(rig.command(2), expected_effort(2, force=force_of(2)))


def test_start_gate_holds_the_first_command_until_a_subscriber_matches(harness):
    rig = Rig(harness, command_sub=False)  # wait_subscribers=1 (the default), nobody listens
    for k in (0, 1):
        rig.state(k)
        rig.ref(k)
        rig.wrench(k)
    harness.spin_for(0.2)
    assert not rig.node.gate_open and rig.node.steps_done == 0
    rig.subscribe_commands()
    assert harness.spin_until(lambda: rig.commands)
    harness.spin_for(0.05)
    # Only the newest state is answered: the older one is stale.
    assert [c.step for c in rig.commands] == [1]
    assert_effort(rig.commands[0], expected_effort(1, force=force_of(1)))


@pytest.mark.parametrize("share, mode", [(0.0, InteractionState.MODE_ASSIST),
                                         (0.5, InteractionState.MODE_ASSIST),
                                         (1.0, InteractionState.MODE_ASSIST),
                                         (1.5, InteractionState.MODE_RESIST),
                                         (-0.2, InteractionState.MODE_RESIST)])
def test_interaction_state_assist_or_resist(harness, share, mode):
    rig = Rig(harness)
    k = 3
    force = force_of(k, share)
    rig.state(k)
    rig.ref(k)
    rig.wrench(k, force)
    cmd = rig.command(k)
    assert harness.spin_until(lambda: rig.inter)
    m = rig.inter[0]
    fs = static_pedal_force(q_of(k), *FS_ARGS)
    assert m.mode == mode
    assert m.step == k and m.header.stamp == stamp(k) and list(m.name) == NAMES
    assert m.static_force == pytest.approx(fs, abs=1e-9)
    assert m.measured_force == pytest.approx(share * fs, abs=1e-9)
    tau_vol, f_vol, _, _ = estimate_voluntary_torque(MODEL, "foot", q_of(k), force)
    np.testing.assert_allclose(m.voluntary_torque, tau_vol, atol=1e-9)
    np.testing.assert_allclose(m.robot_torque, cmd.effort, atol=0)
    assert (m.voluntary_force.x, m.voluntary_force.z) == pytest.approx(tuple(f_vol), abs=1e-9)
    assert_effort(cmd, expected_effort(k, force=force))


def test_no_voluntary_compensation_ignores_the_wrench(harness):
    rig = Rig(harness, compensate_voluntary=False)
    rig.state(1)
    rig.ref(1)
    assert_effort(rig.command(1), expected_effort(1))
    assert not rig.inter


def test_law_switch_by_parameter(harness):
    rig = Rig(harness)
    assert_effort(rig.step(0), expected_effort(0, force=force_of(0)))
    result = rig.node.set_parameters([Parameter("law", value="pd_gravity")])
    assert result[0].successful, result[0].reason
    cmd = rig.step(1)
    assert cmd.law == "pd_gravity"
    assert_effort(cmd, expected_effort(1, PDGravityLaw, force=force_of(1)))
    # The two laws really differ here, so the check above can tell them apart.
    assert np.max(np.abs(expected_effort(1, PDGravityLaw) - expected_effort(1))) > 0.1
    # Gains follow the parameters too.
    assert rig.node.set_parameters([Parameter("kp", value=[40.0, 30.0])])[0].successful
    assert_effort(rig.step(2), expected_effort(2, PDGravityLaw, kp=[40.0, 30.0], force=force_of(2)))


def test_law_switch_by_mode_topic(harness):
    rig = Rig(harness)
    assert_effort(rig.step(0), expected_effort(0, force=force_of(0)))
    rig.pub_mode.publish(ControlMode(exercise="passive", law="pd_gravity", kp=[50.0, 40.0], kv=[5.0, 4.0]))
    assert harness.spin_until(lambda: rig.node.law.name == "pd_gravity")
    cmd = rig.step(1)
    assert cmd.law == "pd_gravity"
    assert_effort(cmd, expected_effort(1, PDGravityLaw, kp=[50.0, 40.0], kv=[5.0, 4.0], force=force_of(1)))
    # A mode naming only the law keeps the gains.
    rig.pub_mode.publish(ControlMode(law="computed_torque"))
    assert harness.spin_until(lambda: rig.node.law.name == "computed_torque")
    assert_effort(rig.step(2), expected_effort(2, kp=[50.0, 40.0], kv=[5.0, 4.0], force=force_of(2)))
    assert not rig.diags


def test_mode_latched_before_the_robot_description_is_applied(harness):
    # The HMI's latched mode may reach the controller before the plant's URDF.
    mode = ControlMode(exercise="passive", law="pd_gravity", kp=[50.0, 40.0], kv=[5.0, 4.0])
    rig = Rig(harness, urdf=False, mode=mode)
    harness.spin_for(0.1)
    rig.send_urdf()
    cmd = rig.step(0)
    assert cmd.law == "pd_gravity"
    assert_effort(cmd, expected_effort(0, PDGravityLaw, kp=[50.0, 40.0], kv=[5.0, 4.0], force=force_of(0)))


@pytest.mark.parametrize("bad, expect", [
    (dict(position=[math.nan, -0.9]), "non-finite"),
    (dict(velocity=[0.1, math.inf]), "non-finite"),
    (dict(acceleration=[math.nan, math.nan]), "non-finite"),
    (dict(names=NAMES + ["ankle"], position=[0.5, -0.9, 0.0], velocity=[0.0] * 3, acceleration=[0.0] * 3),
     "joint names"),
    (dict(position=[0.5]), "expected 2 values"),
    (dict(names=["hip_flexion", "elbow"]), "unknown joint"),
])
def test_bad_reference_is_rejected_and_last_valid_position_held(harness, bad, expect):
    rig = Rig(harness)
    assert_effort(rig.step(0), expected_effort(0, force=force_of(0)))
    cmd = rig.step(1, **bad)
    msgs = rig.wait_diag("rejected reference")
    assert len(msgs) == 1 and expect in msgs[0].message, [d.message for d in rig.diags]
    assert msgs[0].level == DiagnosticStatus.WARN
    hold = (ref_of(0)[0], np.zeros(2), np.zeros(2))
    assert_effort(cmd, expected_effort(1, ref=hold, force=force_of(1)))
    # A valid reference takes over again.
    assert_effort(rig.step(2), expected_effort(2, force=force_of(2)))


def test_bad_reference_ahead_of_its_step_holds_the_last_valid_one(harness):
    # The interpolator sends step k+1's reference when it sees state k, so a
    # bad reference k+1 may arrive before step k is answered: the hold is
    # still the position of reference k, the last valid one.
    rig = Rig(harness)
    rig.ref(0)
    rig.ref(1, position=[math.nan, -0.9])
    harness.spin_for(0.05)
    rig.state(0)
    rig.wrench(0)
    assert_effort(rig.command(0), expected_effort(0, force=force_of(0)))
    rig.state(1)
    rig.wrench(1)
    hold = (ref_of(0)[0], np.zeros(2), np.zeros(2))
    assert_effort(rig.command(1), expected_effort(1, ref=hold, force=force_of(1)))


def test_first_reference_rejected_holds_the_measured_position(harness):
    rig = Rig(harness)
    cmd = rig.step(0, position=[math.nan, 0.0])
    assert rig.wait_diag("rejected reference")
    hold = (q_of(0), np.zeros(2), np.zeros(2))
    assert_effort(cmd, expected_effort(0, ref=hold, force=force_of(0)))


def test_nan_wrench_gives_zero_voluntary_torque(harness):
    rig = Rig(harness)
    rig.state(2)
    rig.ref(2)
    rig.wrench(2, [math.nan, 0.0, -50.0])
    cmd = rig.command(2)
    assert_effort(cmd, expected_effort(2))  # no voluntary torque subtracted
    d = rig.wait_diag("rejected wrench")
    assert len(d) == 1 and d[0].level == DiagnosticStatus.WARN
    harness.spin_for(0.05)
    assert not rig.inter  # no interaction estimate from a bad reading
    # The next good wrench is used again.
    assert_effort(rig.step(3), expected_effort(3, force=force_of(3)))
    assert harness.spin_until(lambda: rig.inter)


def test_unknown_law_on_mode_topic_is_rejected(harness):
    rig = Rig(harness)
    rig.pub_mode.publish(ControlMode(law="telepathy", kp=[1.0, 1.0]))
    d = rig.wait_diag("rejected mode")[0]
    assert d.level == DiagnosticStatus.WARN and "telepathy" in d.message
    cmd = rig.step(0)
    assert cmd.law == "computed_torque"
    assert_effort(cmd, expected_effort(0, force=force_of(0)))  # law and gains unchanged


def test_wrong_length_gains_are_refused(harness):
    rig = Rig(harness)
    for bad in ([1.0, 2.0, 3.0], [-1.0]):
        result = rig.node.set_parameters([Parameter("kp", value=bad)])[0]
        assert not result.successful
        assert "kp" in result.reason
    assert not rig.node.set_parameters([Parameter("law", value="telepathy")])[0].successful
    assert list(rig.node.get_parameter("kp").value) == [16.0]
    assert rig.node.get_parameter("law").value == "computed_torque"
    # A bad gain vector on the mode topic is refused as well.
    rig.pub_mode.publish(ControlMode(law="pd_gravity", kp=[1.0, 2.0, 3.0]))
    assert rig.wait_diag("rejected mode")
    cmd = rig.step(0)
    assert cmd.law == "computed_torque"
    assert_effort(cmd, expected_effort(0, force=force_of(0)))


def test_bad_state_before_the_robot_description_is_rejected_when_it_arrives(harness):
    rig = Rig(harness, urdf=False)
    rig.state(0, names=["hip_flexion", "elbow"])
    rig.ref(0)
    rig.wrench(0)
    harness.spin_for(0.1)
    rig.send_urdf()  # must not raise out of the executor
    assert "unknown joint" in rig.wait_diag("rejected joint state")[0].message
    assert not rig.commands
    assert_effort(rig.step(1), expected_effort(1, force=force_of(1)))


def test_law_switch_is_bumpless(harness):
    """With the blend on, the first command after a switch equals the last
    one of the old law, and the difference then decays to the new law."""
    rig = Rig(harness, switch_blend_s=0.002)
    before = np.array(rig.step(0).effort)
    assert rig.node.set_parameters([Parameter("law", value="pd_gravity")])[0].successful
    first = np.array(rig.step(1).effort)
    assert np.allclose(first, before, atol=1e-9)
    pd_new = expected_effort(1, PDGravityLaw, force=force_of(1))
    assert np.max(np.abs(pd_new - before)) > 0.1  # a real jump avoided
    later = np.array(rig.step(30).effort)
    assert np.allclose(later, expected_effort(30, PDGravityLaw, force=force_of(30)), atol=1e-3)


@pytest.mark.parametrize("mode, expect", [
    (ControlMode(law="pd_gravity", kp=[float("nan"), 1.0]), "kp"),
    (ControlMode(law="pd_gravity", kv=[-5.0]), "kv"),
    (ControlMode(law="impedance", impedance_mass=[1.0, 1.0, 1.0]), "impedance_mass"),
    (ControlMode(law="impedance", impedance_stiffness=[float("inf")]), "impedance_stiffness"),
    (ControlMode(law="impedance", impedance_mass=[0.0]), "impedance_mass"),
    (ControlMode(law="pd_gravity", parameter_names=["no_such_gain"], parameter_values=[1.0]), "no_such_gain"),
])
def test_bad_mode_messages_are_rejected_and_the_law_kept(harness, mode, expect):
    rig = Rig(harness)
    rig.pub_mode.publish(mode)
    d = rig.wait_diag("rejected mode")[0]
    assert d.level == DiagnosticStatus.WARN and expect in d.message, d.message
    cmd = rig.step(0)
    assert cmd.law == "computed_torque"
    assert_effort(cmd, expected_effort(0, force=force_of(0)))


# ---------------------------------------------------------------- every declared law parameter, generated
def law_of(p) -> str:
    """A law whose settings declare `p`."""
    return next(name for name, law in sorted(LAWS.items()) if p.name in {q.name for q in params_of(law.Settings)})


def bad_modes() -> list[tuple[ControlMode, str]]:
    """Every law parameter by name with every value its declaration refuses,
    the arrays of the message out of range, and malformed messages."""
    out = [(ControlMode(law=law_of(p), parameter_names=[p.name], parameter_values=[v]), p.name)
           for p in LAW_PARAMETERS for v in refused_numbers(p)]
    out += [(ControlMode(law="pd_gravity", kp=[1e12, 1.0]), "kp"),                    # declared max 1e7
            (ControlMode(law="computed_torque_rbf", parameter_names=["rbf_centers"],
                         parameter_values=[math.nan]), "rbf_centers"),
            (ControlMode(law="slotine_li_rbf", parameter_names=["sl_rbf_count"],
                         parameter_values=[math.inf]), "sl_rbf_count"),                # was an OverflowError
            (ControlMode(law="pd_gravity", parameter_names=["kp", "kv"], parameter_values=[1.0]), "values"),
            (ControlMode(law="pd_gravity", parameter_names=["kp"], parameter_values=[1.0, 2.0]), "values"),
            (ControlMode(law="pd_gravity", kp=[1.0], parameter_names=["kp"], parameter_values=[2.0]), "twice"),
            (ControlMode(law="pd_gravity", joint_names=["hip_flexion", "ankle"], kp=[1.0, 2.0]), "joint_names")]
    return out


def test_every_bad_mode_is_rejected_with_one_warning_and_the_old_law_goes_on(harness):
    """Generated from the declarations: each refused value of each law
    parameter on /rehab/mode gives one WARN naming it, and the commands keep
    coming from the previous law with its gains."""
    rig = Rig(harness)
    assert_effort(rig.step(0), expected_effort(0, force=force_of(0)))
    for i, (mode, name) in enumerate(bad_modes()):
        rig.pub_mode.publish(mode)
        assert harness.spin_until(lambda i=i: len(rig.diag("rejected mode")) > i, timeout=5.0), (name, mode)
        d = rig.diag("rejected mode")[i]
        assert d.level == DiagnosticStatus.WARN and name in d.message and "law kept" in d.message, d.message
        assert rig.node.law.name == "computed_torque"
    harness.spin_for(0.05)
    assert len(rig.diag("rejected mode")) == len(bad_modes())      # one warning per message
    for k in (1, 2, 3):
        cmd = rig.step(k)
        assert cmd.law == "computed_torque"
        assert_effort(cmd, expected_effort(k, force=force_of(k)))


def test_a_mode_with_the_joints_in_another_order_is_applied_in_the_robots_order(harness):
    rig = Rig(harness)
    rig.pub_mode.publish(ControlMode(law="pd_gravity", joint_names=NAMES[::-1], kp=[40.0, 50.0], kv=[4.0, 5.0]))
    assert harness.spin_until(lambda: rig.node.law.name == "pd_gravity")
    assert_effort(rig.step(0), expected_effort(0, PDGravityLaw, kp=[50.0, 40.0], kv=[5.0, 4.0], force=force_of(0)))
    assert not rig.diag("rejected mode")


def test_every_law_parameter_set_at_run_time_is_checked(harness):
    """ros2 param set: a refused value of any law parameter leaves the law running."""
    rig = Rig(harness)
    for p in LAW_PARAMETERS:
        for v in refused_numbers(p):
            value = [v] if isinstance(p.default, list) else v
            if isinstance(p.default, int) and math.isfinite(v) and float(v).is_integer():
                value = int(v)
            elif isinstance(p.default, int):
                continue            # an int parameter cannot carry NaN or a fraction through rclpy
            result = rig.node.set_parameters([Parameter(p.name, value=value)])[0]
            assert not result.successful and p.name in result.reason, (p.name, v, result.reason)
    assert_effort(rig.step(0), expected_effort(0, force=force_of(0)))


def test_parameters_read_at_start_are_refused_at_run_time(harness):
    rig = Rig(harness)
    for name, value in (("rate_hz", 500.0), ("wrench_topic", ""), ("wait_subscribers", 0)):
        result = rig.node.set_parameters([Parameter(name, value=value)])[0]
        assert not result.successful and name in result.reason and "restart" in result.reason
    assert_effort(rig.step(0), expected_effort(0, force=force_of(0)))
