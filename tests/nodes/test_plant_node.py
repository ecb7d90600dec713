"""The plant node, launch-free: lockstep stepping, every bad command, the
watchdog, emergency stop and reset, saturation, the latched URDF."""
from __future__ import annotations

import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from node_harness import params
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from rehab_contracts.qos import DIAGNOSTICS_QOS, LATCHED_QOS, LOOP_QOS, SAFETY_QOS
from rehab_contracts.stamps import stamp_to_ns, step_of
from rehab_contracts.topics import (
    COMMAND,
    DIAGNOSTICS,
    ESTOP_SERVICE,
    JOINT_STATES,
    RESET_SERVICE,
    ROBOT_DESCRIPTION,
    SAFETY,
)
from rehab_hw_sim.plant_node import PlantNode
from rehab_msgs.msg import EffortCommand, SafetyStatus
from rehab_msgs.srv import StopReset

Q0 = [0.4894678648443908, -0.991974178964503]
NAMES = ["hip_flexion", "knee_flexion"]


class Probe:
    """Plays the controller: answers states, collects everything."""

    def __init__(self, harness, effort=None) -> None:
        self.node = harness.helper("probe")
        self.states: list[JointState] = []
        self.diags: list = []
        self.safety: list[SafetyStatus] = []
        self.urdf: list[str] = []
        self.answer = effort  # callable(state) -> EffortCommand | None
        self.pub = self.node.create_publisher(EffortCommand, COMMAND, LOOP_QOS)
        self.node.create_subscription(JointState, JOINT_STATES, self.on_state, LOOP_QOS)
        self.node.create_subscription(DiagnosticArray, DIAGNOSTICS, lambda m: self.diags.extend(m.status),
                                      DIAGNOSTICS_QOS)
        self.node.create_subscription(SafetyStatus, SAFETY, self.safety.append, SAFETY_QOS)
        self.node.create_subscription(String, ROBOT_DESCRIPTION, lambda m: self.urdf.append(m.data),
                                      LATCHED_QOS)

    def on_state(self, msg: JointState) -> None:
        self.states.append(msg)
        if self.answer is not None:
            cmd = self.answer(msg)
            if cmd is not None:
                self.pub.publish(cmd)

    def diag_messages(self, what: str) -> list[str]:
        return [d.message for d in self.diags if what in d.name]


def command(state: JointState, effort, names=NAMES, commander: str = "probe", claim: int = 1) -> EffortCommand:
    c = EffortCommand(commander=commander, claim=claim)
    c.header.stamp = state.header.stamp
    c.step = step_of(state.header.stamp, 1000.0)
    c.name = list(names)
    c.effort = [float(e) for e in effort]
    return c


def gravity_hold(state: JointState) -> EffortCommand:
    # Hold the leg with the real plant's gravity (0.8 G0): nominal G0 scaled.
    from rehab_contracts.zhang2011_model import gravity_g0

    return command(state, 0.8 * gravity_g0(np.array(state.position)))


def make_plant(harness, claimed: bool = True, **overrides) -> PlantNode:
    base = dict(initial_positions=Q0, patient_share=0.0, pedal_noise_std_n=0.0, start_grace_s=0.05,
                wait_subscribers=1, lockstep_timeout_s=0.2)
    base.update(overrides)
    plant = harness.add(PlantNode(parameter_overrides=params(**base)))
    if claimed:
        assert harness.claim().granted
    return plant


def test_lockstep_steps_once_per_command(harness):
    probe = Probe(harness, gravity_hold)
    make_plant(harness)
    assert harness.spin_until(lambda: len(probe.states) >= 50)
    stamps = [stamp_to_ns(s.header.stamp) for s in probe.states[:50]]
    assert stamps == [k * 1_000_000 for k in range(50)]
    assert probe.states[0].name == NAMES
    # Held by gravity compensation of the real plant: the leg does not move.
    assert np.allclose(probe.states[49].position, Q0, atol=1e-3)
    assert not probe.diag_messages("rejected")


def test_robot_description_is_latched(harness):
    make_plant(harness)
    probe = Probe(harness)  # joins after the plant published
    assert harness.spin_until(lambda: probe.urdf)
    assert "hip_flexion" in probe.urdf[0]


@pytest.mark.parametrize("bad, expect", [
    (lambda s: command(s, [math.nan, 0.0]), "non-finite"),
    (lambda s: command(s, [0.0, math.inf]), "non-finite"),
    (lambda s: command(s, [0.0, 0.0, 0.0], NAMES + ["ankle"]), "joints"),
    (lambda s: command(s, [0.0]), "joints"),
    (lambda s: command(s, [0.0, 0.0], ["hip_flexion", "elbow"]), "unknown joint"),
])
def test_bad_command_is_rejected_and_plant_holds(harness, bad, expect):
    def answer(s):
        return bad(s) if step_of(s.header.stamp, 1000.0) == 5 else gravity_hold(s)

    probe = Probe(harness, answer)
    plant = make_plant(harness)
    assert harness.spin_until(lambda: len(probe.states) >= 20)
    msgs = probe.diag_messages("rejected command")
    assert msgs and expect in msgs[0], msgs
    # It stepped on (no deadlock, no timeout) with its hold torque, and the
    # hold torque is gravity compensation of the nominal model.
    assert plant.counters["lockstep_timeouts"] == 0
    assert plant.gate.rejected_total == 1
    applied = np.array(probe.states[6].effort)
    assert np.all(np.isfinite(applied))
    assert np.allclose(probe.states[19].position, Q0, atol=2e-3)
    assert plant.sim.safety.state == 0


def test_a_silent_commander_is_a_fault_and_the_leg_is_held(harness):
    # Answer the first 10 steps, then go silent (alive, but no command).
    def answer(s):
        return gravity_hold(s) if step_of(s.header.stamp, 1000.0) < 10 else None

    probe = Probe(harness, answer)
    plant = make_plant(harness, lockstep_timeout_s=0.05, watchdog_s=0.005)
    # After one silent timeout: safe hold, then the hold torque at the wall clock's pace.
    assert harness.spin_until(lambda: plant.sim.step_index >= 40, timeout=20)
    assert plant.counters["lockstep_timeouts"] == 1
    assert plant.counters["commander_faults"] == 1
    assert plant.sim.safety.state == 1  # SAFE_HOLD
    assert "silent" in plant.sim.safety.reason and "'probe'" in plant.sim.safety.reason
    assert harness.spin_until(lambda: any(s.state == SafetyStatus.STATE_SAFE_HOLD for s in probe.safety))
    assert probe.diag_messages("safety")
    # Safe hold keeps the leg where it was: never dropped.
    assert np.allclose(probe.states[-1].position, Q0, atol=5e-3)


def test_emergency_stop_latches_until_reset(harness):
    probe = Probe(harness, gravity_hold)
    plant = make_plant(harness)
    client = probe.node.create_client(StopReset, ESTOP_SERVICE)
    reset = probe.node.create_client(StopReset, RESET_SERVICE)
    assert harness.spin_until(lambda: len(probe.states) >= 10)
    fut = client.call_async(StopReset.Request(requester="test", reason="patient pressed the button"))
    assert harness.spin_until(fut.done)
    assert fut.result().success
    n = len(probe.states)
    assert harness.spin_until(lambda: len(probe.states) >= n + 30)
    after = probe.states[-1]
    assert plant.sim.safety.state == 2
    assert np.allclose(after.velocity, 0.0) and np.allclose(after.effort, 0.0)  # brakes, torque off
    assert harness.spin_until(lambda: any(s.state == SafetyStatus.STATE_ESTOP for s in probe.safety))
    # Commands do not clear it; an explicit reset does.
    assert plant.sim.safety.state == 2
    fut = reset.call_async(StopReset.Request(requester="therapist", reason="checked"))
    assert harness.spin_until(fut.done)
    assert plant.sim.safety.state == 0


def test_torque_is_saturated(harness):
    probe = Probe(harness, lambda s: command(s, [1e4, -1e4]))
    plant = make_plant(harness, effort_limits=[50.0, 30.0], velocity_limits=[100.0, 100.0])
    assert harness.spin_until(lambda: len(probe.states) >= 3)
    assert probe.states[2].effort == pytest.approx([50.0, -30.0])
    assert plant.sim.safety.saturations >= 2


def test_invalid_parameter_refuses_to_start(harness):
    with pytest.raises(ValueError, match="patient_share"):
        PlantNode(parameter_overrides=params(patient_share=2.0))
    with pytest.raises(ValueError, match="initial_positions"):
        PlantNode(parameter_overrides=params(initial_positions=[0.1, 0.2, 0.3]))
    with pytest.raises(ValueError, match="joint limits"):
        PlantNode(parameter_overrides=params(initial_positions=[0.1, 1.0]))


def test_realtime_counts_deadline_misses_and_holds_the_last_command(harness):
    # Answer only the first 20 steps, then go silent: every later period is a
    # deadline miss with the previous command held, until the watchdog trips.
    def answer(s):
        return gravity_hold(s) if step_of(s.header.stamp, 200.0) < 20 else None

    probe = Probe(harness, answer)
    plant = make_plant(harness, mode="realtime", rate_hz=200.0, watchdog_s=0.05)
    assert harness.spin_until(lambda: plant.sim.step_index >= 120, timeout=20)
    assert plant.counters["deadline_misses"] >= 80
    assert plant.sim.safety.state == 1 and "watchdog" in plant.sim.safety.reason
    # Safe hold compensates gravity on the nominal model (25 % above the real
    # plant's), so the stiff PD settles a little above the hold position:
    # the leg is held, never dropped.
    q = np.array(probe.states[-1].position)
    assert np.all(np.abs(q - Q0) < 0.02), q
    assert q[0] >= Q0[0] - 1e-3


def test_a_commander_missing_from_the_graph_for_a_moment_is_not_lost(harness):
    """Discovery may drop a starved process's node for a moment on a loaded machine: the holder counts as
    gone only after COMMANDER_ABSENT_S missing (the clock is the call's own `now`: no waiting here)."""
    probe = Probe(harness, gravity_hold)
    plant = make_plant(harness)
    assert harness.spin_until(lambda: len(probe.states) >= 5)
    assert plant.gate.claim.holder == "probe" and plant.sub_cmd.get_publisher_count() >= 1
    alive = {"probe": True}
    plant.node_alive = lambda name: alive.get(name, False)
    t0 = 1e6                                   # far from the node's own clock: every graph check is due
    assert plant.commander_present(t0)
    alive["probe"] = False
    absent = plant.COMMANDER_ABSENT_S
    assert plant.commander_present(t0 + 0.2)                      # missing: not yet gone
    assert plant.commander_present(t0 + 0.2 + absent * 0.9)
    alive["probe"] = True
    assert plant.commander_present(t0 + 0.4 + absent)             # back: present again, the absence forgotten
    alive["probe"] = False
    assert plant.commander_present(t0 + 0.6 + absent)
    assert not plant.commander_present(t0 + 0.8 + 2 * absent)     # missing for longer: gone


def test_a_command_handled_after_the_sessions_end_is_counted_in_a_last_status_again(harness):
    """A command taken before the end but handled after it (an executor
    callback that waited while the session finished) is counted, nothing is
    applied, and draining() sends the last status again with it."""
    probe = Probe(harness, gravity_hold)
    plant = make_plant(harness, duration_s=0.05)
    assert harness.spin_until(lambda: plant.finished)
    steps, before = plant.sim.step_index, plant.gate.rejected_total
    assert harness.spin_until(lambda: probe.safety and probe.safety[-1].state == SafetyStatus.STATE_FINISHED)
    n = len(probe.safety)
    plant.on_command(command(probe.states[-1], [9.0, 9.0], commander="intruder"))
    assert plant.sim.step_index == steps and plant.gate.rejected_total == before + 1
    assert plant.draining() is False
    assert harness.spin_until(lambda: len(probe.safety) > n)
    last = probe.safety[-1]
    assert last.state == SafetyStatus.STATE_FINISHED and last.rejected_commands == before + 1
    plant.draining()
    harness.spin_for(0.2)
    assert len(probe.safety) == n + 1                     # once per batch of late commands, not per call
