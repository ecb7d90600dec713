"""The plant's safety machinery, launch-free (issue 11): one commander holds
the command claim and nobody else wins a step; bad commands never displace
the holder's; an emergency stop of any length resumes without a torque step
or a second fault; realtime starts only once the commander answered, and
checks step ids too."""
from __future__ import annotations

import math

import numpy as np
from node_harness import params
from sensor_msgs.msg import JointState
from test_plant_node import NAMES, Q0, Probe, command, gravity_hold, make_plant

from rehab_contracts.codes import SafetyState
from rehab_contracts.qos import LOOP_QOS
from rehab_contracts.stamps import step_of
from rehab_contracts.topics import COMMAND, ESTOP_SERVICE, JOINT_STATES, RESET_SERVICE
from rehab_hw_sim.core.command_gate import FOREIGN, INVALID, WRONG_STEP
from rehab_msgs.msg import EffortCommand
from rehab_msgs.srv import StopReset

RATE = 1000.0


class Holder(Probe):
    """The claim holder ("probe"): gravity hold, every command it sent kept by step."""

    def __init__(self, harness, rate_hz: float = RATE, answer=None) -> None:
        self.sent: dict[int, list[float]] = {}
        self.rate_hz = rate_hz
        self.shape = answer
        super().__init__(harness, self.respond)

    def respond(self, state: JointState) -> EffortCommand | None:
        cmd = (self.shape or gravity_hold)(state)
        if cmd is not None:
            cmd.step = step_of(state.header.stamp, self.rate_hz)
            self.sent.setdefault(int(cmd.step), list(cmd.effort))
        return cmd


class Intruder:
    """A second commander: on every state and every `period_s` of wall time
    it publishes a command for the plant's current step (right step id)."""

    def __init__(self, harness, make, name: str = "intruder", period_s: float = 0.001,
                 rate_hz: float = RATE) -> None:
        self.node = harness.helper(name)
        self.make, self.rate_hz = make, rate_hz
        self.pub = self.node.create_publisher(EffortCommand, COMMAND, LOOP_QOS)
        self.last: JointState | None = None
        self.sent = 0
        self.active = True
        self.node.create_subscription(JointState, JOINT_STATES, self.on_state, LOOP_QOS)
        self.node.create_timer(period_s, self.send)

    def on_state(self, msg: JointState) -> None:
        self.last = msg
        self.send()

    def send(self) -> None:
        if not self.active or self.last is None:
            return
        cmd = self.make(self.last)
        cmd.step = step_of(self.last.header.stamp, self.rate_hz)
        self.pub.publish(cmd)
        self.sent += 1


def plausible(state: JointState) -> EffortCommand:
    """Well formed, in the limits, 15 N m off the holder's gravity hold."""
    c = gravity_hold(state)
    c.commander, c.claim = "intruder", 1
    c.effort = [c.effort[0] + 15.0, c.effort[1] - 15.0]
    return c


def applied_by_step(holder: Holder) -> dict[int, list[float]]:
    """Step k -> the torque the plant applied over step k (state k+1's effort)."""
    out = {}
    for s in holder.states:
        k = step_of(s.header.stamp, holder.rate_hz)
        if k >= 1:
            out[k - 1] = list(s.effort)
    return out


def settle(harness, intruder: Intruder, plant, kind: str) -> None:
    """Stop the intruder, then spin until the plant has seen all it sent."""
    intruder.active = False
    harness.spin_until(lambda: plant.gate.rejected[kind] >= intruder.sent, timeout=5.0)
    harness.spin_for(0.2)


def test_a_second_commander_wins_no_step_and_is_counted(harness):
    holder = Holder(harness)
    plant = make_plant(harness)
    intruder = Intruder(harness, plausible)
    assert harness.spin_until(lambda: plant.sim.step_index >= 300 and intruder.sent > 300, timeout=60)
    settle(harness, intruder, plant, FOREIGN)
    applied = applied_by_step(holder)
    steps = sorted(applied)
    assert len(steps) > 200 and intruder.sent > 200
    won = [k for k in steps if not np.allclose(applied[k], holder.sent[k], rtol=0, atol=1e-12)]
    assert won == []
    assert plant.gate.rejected[FOREIGN] == intruder.sent
    assert plant.gate.rejected[WRONG_STEP] == plant.gate.rejected[INVALID] == 0
    assert plant.counters["lockstep_timeouts"] == 0 and plant.sim.safety.state == SafetyState.OK
    assert holder.diag_messages("rejected foreign command")
    last = holder.safety[-1]
    assert last.rejected_foreign == plant.gate.rejected[FOREIGN] or last.rejected_foreign > 0
    assert last.commander == "probe"


def test_bad_foreign_commands_never_displace_the_holders(harness):
    bad = [lambda s: command(s, [math.nan, 0.0], commander="intruder"),
           lambda s: command(s, [0.0], ["hip_flexion"], commander="intruder"),
           lambda s: command(s, [math.inf, 1.0, 2.0], NAMES + ["ankle"], commander="intruder")]
    holder = Holder(harness)
    plant = make_plant(harness)
    n = {"i": 0}

    def rotating(state):
        n["i"] += 1
        return bad[n["i"] % len(bad)](state)

    intruder = Intruder(harness, rotating)
    assert harness.spin_until(lambda: plant.sim.step_index >= 300 and intruder.sent > 300, timeout=60)
    settle(harness, intruder, plant, FOREIGN)
    applied = applied_by_step(holder)
    assert len(applied) > 200
    assert all(np.allclose(applied[k], holder.sent[k], rtol=0, atol=1e-12) for k in applied)
    assert plant.gate.rejected[FOREIGN] == intruder.sent and plant.gate.rejected[INVALID] == 0
    assert np.allclose(holder.states[-1].position, Q0, atol=2e-3)
    assert plant.sim.safety.state == SafetyState.OK


def test_a_commander_copying_the_holders_identity_is_caught(harness):
    """Name and claim id are on the wire: a process that copies them is
    caught on its first answer to a step the holder answered too (at most
    that one step won), and the plant holds the leg: it cannot tell which
    of the two commands was the holder's."""
    holder = Holder(harness)
    plant = make_plant(harness)
    assert harness.spin_until(lambda: plant.sim.step_index >= 50, timeout=10)

    def impostor(state):
        c = plausible(state)
        c.commander = "probe"
        return c

    intruder = Intruder(harness, impostor)
    assert harness.spin_until(lambda: plant.sim.safety.state == SafetyState.SAFE_HOLD, timeout=10)
    k_hold = plant.sim.step_index
    intruder.active = False
    assert "impersonated" in plant.sim.safety.reason and "'probe'" in plant.sim.safety.reason
    applied = applied_by_step(holder)
    won = [k for k in applied if k < k_hold - 1 and not np.allclose(applied[k], holder.sent[k], atol=1e-12)]
    print(f"\nimpostor: caught at step {k_hold} after {intruder.sent} command(s), {len(won)} step(s) won")
    assert len(won) <= 1 and plant.gate.rejected[FOREIGN] >= 1
    assert harness.spin_until(lambda: any("impersonated" in m for m in holder.diag_messages("safety")), timeout=5)


def test_a_second_claim_is_refused_while_the_holder_lives(harness):
    Holder(harness)
    plant = make_plant(harness)
    second = harness.claim("intruder")
    assert not second.granted and second.holder == "probe" and "probe" in second.message
    assert harness.claim("probe").granted           # the holder asking again keeps its claim
    assert plant.gate.claim.holder == "probe" and plant.gate.claim.claim == 1


def test_estop_then_reset_ramps_the_torque_back_without_a_step(harness):
    """Held 1.5 s (simulated) with the brakes on, then reset while the
    commander asks for 40 N m more on the hip than before: the torque
    re-enters at what carried the limb when the brakes caught it (the torque
    applied just before the stop, not the nominal model's 25 % heavier
    gravity) and moves to the command over reset_ramp_s, never stepping more
    than the limb's own motion makes it."""
    offset = {"tau": np.zeros(2)}
    extra = np.array([40.0, 0.0])

    def answer(state):
        c = gravity_hold(state)
        c.effort = list(np.array(c.effort) + offset["tau"])
        return c

    holder = Holder(harness, answer=answer)
    plant = make_plant(harness)
    estop = holder.node.create_client(StopReset, ESTOP_SERVICE)
    reset = holder.node.create_client(StopReset, RESET_SERVICE)
    assert harness.spin_until(lambda: plant.sim.step_index >= 300, timeout=20)
    fut = estop.call_async(StopReset.Request(requester="test", reason="button"))
    assert harness.spin_until(fut.done) and fut.result().success
    k_stop = plant.sim.step_index
    assert harness.spin_until(lambda: plant.sim.step_index >= k_stop + 1500, timeout=30)
    offset["tau"] = extra
    fut = reset.call_async(StopReset.Request(requester="test", reason="checked"))
    assert harness.spin_until(fut.done) and fut.result().success
    k_reset = plant.sim.step_index
    ramp = int(round(plant.sim.safety.limits.reset_ramp_s * RATE))
    assert harness.spin_until(lambda: plant.sim.step_index >= k_reset + ramp + 100, timeout=30)
    applied = applied_by_step(holder)
    before = np.array([applied[k] for k in range(k_stop - 200, k_stop - 1)])
    during = np.array([applied[k] for k in range(k_stop + 5, k_stop + 1400)])
    after = np.array([applied[k] for k in range(k_reset, k_reset + ramp + 50)])
    assert np.allclose(during, 0.0)                  # brakes on, torque off
    braked = min(k for k in applied if k >= 300 and not np.any(applied[k]))
    carried = np.array(applied[braked - 1])          # the last torque before the brakes
    q_braked = next(np.array(x.position) for x in holder.states if step_of(x.header.stamp, RATE) == braked)
    nominal = plant.sim.safety.gravity(q_braked)     # the nominal model's gravity there
    asked = np.array(holder.sent[k_reset])
    first_02 = np.abs(after[: int(0.2 * RATE)]).max(axis=0)
    steps = np.abs(np.diff(after, axis=0)).max(axis=0)
    print(f"\npeak |tau| before the stop {np.abs(before).max(axis=0)}, first 0.2 s after the reset {first_02}; "
          f"first torque after the reset {after[0]} (carried {carried}, nominal gravity {nominal}, asked {asked}); "
          f"largest change per period {steps}")
    assert np.all(np.abs(after[0] - carried) < 2.0), (after[0], carried)
    assert abs(asked[0] - carried[0]) > 10.0         # the command is far from it: a step if not ramped
    assert np.all(steps < 1.0), steps
    assert np.all(first_02 <= np.abs(before).max(axis=0) + 0.2 / 0.5 * extra + 2.0)
    assert np.allclose(after[-1], holder.sent[k_reset + ramp + 49], atol=1e-9)  # the ramp ends on the command
    assert plant.sim.safety.state == SafetyState.OK
    assert [e for _, e in plant.sim.safety.events if e.startswith("safe hold")] == []


def test_realtime_waits_for_the_commanders_first_answer(harness):
    """A commander that answers step 0 only after 0.4 s: the plant does not
    step (no deadline miss, no watchdog) until then."""
    rate = 200.0
    holder = Holder(harness, rate_hz=rate, answer=lambda s: None if step_of(s.header.stamp, rate) == 0
                    else gravity_hold(s))
    plant = make_plant(harness, mode="realtime", rate_hz=rate, watchdog_s=0.05)
    assert harness.spin_until(lambda: holder.states, timeout=10)
    harness.spin_for(0.4)
    assert plant.sim.step_index == 0 and len(holder.states) == 1   # waiting, not stepping
    assert plant.counters["deadline_misses"] == 0
    holder.pub.publish(gravity_hold(holder.states[0]))              # the late answer to step 0
    assert harness.spin_until(lambda: plant.sim.step_index >= 60, timeout=10)
    assert plant.sim.safety.state == SafetyState.OK, plant.sim.safety.reason


def test_realtime_rejects_commands_for_another_step(harness):
    """Five answers carry a future step's id (and 30 N m more): none is
    applied, each is a wrong-step rejection and a deadline miss. (A stale id
    of a step already answered is a second answer: test_command_gate.)"""
    rate = 200.0
    wrong = range(20, 25)
    holder = Holder(harness, rate_hz=rate)

    def answer(state):
        c = gravity_hold(state)
        k = step_of(state.header.stamp, rate)
        if k in wrong:
            c.step = k + 50
            c.effort = [c.effort[0] + 30.0, c.effort[1]]
        else:
            c.step = k
            holder.sent[k] = list(c.effort)
        return c

    holder.answer = answer
    plant = make_plant(harness, mode="realtime", rate_hz=rate, watchdog_s=0.1)
    assert harness.spin_until(lambda: plant.sim.step_index >= 60, timeout=10)
    late = plant.counters["deadline_misses"] - len(wrong)   # the harness's own late answers (stale: wrong step too)
    assert plant.gate.rejected[WRONG_STEP] >= len(wrong)
    assert late >= plant.gate.rejected[WRONG_STEP] - len(wrong)
    applied = applied_by_step(holder)
    sent = np.array(list(holder.sent.values()))
    assert all(np.min(np.abs(sent[:, 0] - a[0])) < 1e-9 for a in applied.values())  # only the valid ones
    assert holder.diag_messages("wrong step")
    assert plant.sim.safety.state == SafetyState.OK


def test_realtime_refuses_a_commander_at_another_rate(harness):
    """Step ids of a commander at 500 Hz against a 200 Hz plant: none is
    this step's answer, so none is applied and the watchdog trips."""
    def at_500(state):
        c = gravity_hold(state)
        c.step = step_of(state.header.stamp, 500.0)
        return c

    Probe(harness, at_500)
    plant = make_plant(harness, mode="realtime", rate_hz=200.0, watchdog_s=0.05)
    assert harness.spin_until(lambda: plant.sim.safety.state == SafetyState.SAFE_HOLD, timeout=10)
    assert "watchdog" in plant.sim.safety.reason
    assert plant.gate.rejected[WRONG_STEP] >= 8


class LoopWatch:
    """Records what the loop did: states, references, safety statuses."""

    def __init__(self, harness) -> None:
        from rehab_contracts.qos import SAFETY_QOS
        from rehab_contracts.topics import REFERENCE, SAFETY
        from rehab_msgs.msg import Reference, SafetyStatus

        self.node = harness.helper("loop_watch")
        self.q: dict[int, np.ndarray] = {}
        self.tau: dict[int, np.ndarray] = {}
        self.ref: dict[int, np.ndarray] = {}
        self.safety: list = []
        self.node.create_subscription(JointState, JOINT_STATES, self.on_state, LOOP_QOS)
        self.node.create_subscription(Reference, REFERENCE, lambda m: self.ref.__setitem__(
            int(m.step), np.array(m.position)), LOOP_QOS)
        self.node.create_subscription(SafetyStatus, SAFETY, self.safety.append, SAFETY_QOS)

    def on_state(self, msg: JointState) -> None:
        k = step_of(msg.header.stamp, RATE)
        self.q[k] = np.array(msg.position)
        if k >= 1:
            self.tau[k - 1] = np.array(msg.effort)   # applied over step k-1


def test_estop_of_the_loop_resumes_bumplessly(harness):
    """The zhang2011 loop (plant, controller, interpolator) in this process:
    1.5 s of tracking, 1.5 s of emergency stop, reset. The controller froze,
    the reference held and restarted from the limb, the plant ramped the
    torque: no torque beyond the pre-stop envelope, no second fault, and the
    tracking error back under 0.05 rad within 1 s after the blend."""
    from rehab_control.controller_node import ControllerNode
    from rehab_control.interpolator_node import InterpolatorNode
    from rehab_hw_sim.plant_node import PlantNode

    watch = LoopWatch(harness)
    plant = harness.add(PlantNode(parameter_overrides=params(
        initial_positions=Q0, wait_subscribers=3, start_grace_s=0.05)))
    controller = harness.add(ControllerNode(parameter_overrides=params(
        law="computed_torque_rbf", kp=[16.0], kv=[8.0], wait_subscribers=1)))
    harness.add(InterpolatorNode(parameter_overrides=params(source="circle", wait_subscribers=2)))
    estop = watch.node.create_client(StopReset, ESTOP_SERVICE)
    reset = watch.node.create_client(StopReset, RESET_SERVICE)
    assert harness.spin_until(lambda: plant.sim.step_index >= 1500, timeout=60)
    fut = estop.call_async(StopReset.Request(requester="test", reason="patient pressed the button"))
    assert harness.spin_until(fut.done)
    k_stop = plant.sim.step_index
    assert harness.spin_until(lambda: plant.sim.step_index >= k_stop + 1500, timeout=60)
    assert controller.frozen and controller.frozen_steps > 1000
    fut = reset.call_async(StopReset.Request(requester="test", reason="checked"))
    assert harness.spin_until(fut.done)
    k_reset = plant.sim.step_index
    blend = int(0.5 * RATE)
    assert harness.spin_until(lambda: plant.sim.step_index >= k_reset + blend + 1000, timeout=60)
    harness.spin_for(0.1)
    tau = watch.tau
    before = np.array([tau[k] for k in range(k_stop - 1000, k_stop)])
    after = np.array([tau[k] for k in range(k_reset, k_reset + 200)])
    err = np.array([np.abs(watch.q[k] - watch.ref[k]) for k in range(k_reset + blend, k_reset + blend + 1000)])
    peak_before, peak_after = np.abs(before).max(axis=0), np.abs(after).max(axis=0)
    step_before, step_after = (np.abs(np.diff(x, axis=0)).max(axis=0) for x in (before, after))
    recovered = next((i for i, e in enumerate(err) if np.all(err[i:] < 0.05)), None)
    print(f"\nloop e-stop: peak |tau| 1 s before the stop {peak_before} N m, first 0.2 s after the reset "
          f"{peak_after} N m; largest change per period before {step_before}, after the reset {step_after} N m"
          f"; |e| after the blend max {err.max(axis=0)} rad, < 0.05 rad from {recovered} ms after the blend")
    assert np.all(peak_after <= 1.05 * peak_before + 0.5), (peak_after, peak_before)   # the pre-stop envelope
    assert np.all(step_after <= 2.0 * step_before + 0.5), (step_after, step_before)   # no torque step
    assert recovered is not None and recovered < 1000
    assert not [e for _, e in plant.sim.safety.events if e.startswith("safe hold")]
    assert plant.sim.safety.state == SafetyState.OK and not controller.frozen


def test_a_non_finite_state_is_the_plants_own_fault(harness):
    """The dynamics give NaN (as a moving link without mass did) at step 50:
    the plant names itself ("plant: non-finite state"), goes to its safe
    state (brakes, torque off), never publishes the NaN, never blames the
    commander, and the session steps on with the brakes on."""
    holder = Holder(harness)
    plant = make_plant(harness)
    assert harness.spin_until(lambda: plant.sim.step_index >= 50, timeout=20)
    plant.hw.sim.plant.acceleration_floats = lambda q, v, tau: [math.nan] * len(q)   # the simulated component's dynamics
    assert harness.spin_until(lambda: plant.sim.step_index >= 150, timeout=20)
    s = plant.sim.safety
    assert s.state == SafetyState.ESTOP and s.reason.startswith("plant: non-finite state"), s.reason
    assert harness.spin_until(lambda: holder.diag_messages("plant fault"), timeout=5)
    assert holder.diag_messages("plant fault")[0].startswith("plant: non-finite state")
    assert plant.counters["commander_faults"] == 0 and plant.counters["lockstep_timeouts"] == 0
    assert not holder.diag_messages("commander lost")
    assert all(np.all(np.isfinite(x.position)) and np.all(np.isfinite(x.velocity)) and np.all(np.isfinite(x.effort))
               for x in holder.states)
    assert harness.spin_until(lambda: any(m.state == SafetyState.ESTOP and "non-finite" in m.reason
                                          for m in holder.safety), timeout=5)
