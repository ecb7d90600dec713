"""The managed loop, launch-free: the default set's plant, controller and
interpolator built inside a LoopManager in this process, the loop run in a
thread, the executor in its own; exceptions injected into a node's loop
update and into executor callbacks (a mode, a plan) are contained: named,
the plant in its safe hold, the loop going on."""
from __future__ import annotations

import sys
import threading
import time

import numpy as np
import pytest
from node_harness import params

from rehab_contracts.codes import SafetyState
from rehab_contracts.loop_manager import LoopManager
from rehab_contracts.node_main import make_executor
from rehab_contracts.qos import LATCHED_QOS
from rehab_contracts.topics import ESTOP_SERVICE, MODE, PLAN
from rehab_control.controller_node import ControllerNode
from rehab_control.interpolator_node import InterpolatorNode
from rehab_hw_sim.plant_node import PlantNode
from rehab_msgs.msg import ControlMode, ExercisePlan
from rehab_msgs.srv import StopReset
from rehab_tools.nodeset import load_nodeset

STEPS = 400


class Injected(RuntimeError):
    """The fault a test injects."""


def _params(node: str, **extra):
    p = dict(load_nodeset("zhang2011").node(node).parameters)
    p.update(extra)
    return params(**p)


class Loop:
    """Plant, controller, interpolator (and helper nodes) under one manager."""

    def __init__(self, controller_cls=ControllerNode, duration_s: float = STEPS / 1000, sim_time: bool = False,
                 **plant) -> None:
        self.manager = LoopManager()
        extra = {"use_sim_time": True} if sim_time else {}
        with self.manager:
            self.plant = PlantNode(parameter_overrides=_params(
                "plant", wait_subscribers=2, duration_s=duration_s, start_grace_s=0.05, **plant, **extra))
            self.controller = controller_cls(parameter_overrides=_params("controller", wait_subscribers=1,
                                                                         **extra))
            self.interpolator = InterpolatorNode(parameter_overrides=_params("interpolator", wait_subscribers=2,
                                                                             **extra))
        self.manager.finalize([self.plant, self.controller, self.interpolator])
        self.executor = make_executor("single")
        self.helpers = []
        for n in (self.plant, self.controller, self.interpolator):
            self.executor.add_node(n)
        self.stop = threading.Event()
        self.error: list[BaseException] = []

    def helper(self, name: str):
        import rclpy

        node = rclpy.create_node(name)
        self.helpers.append(node)
        self.executor.add_node(node)
        return node

    def start(self) -> None:
        self.manager.start_executor(self.executor)

        def run() -> None:
            try:
                self.manager.run(lambda: not self.stop.is_set(), None)
            except BaseException as exc:  # noqa: BLE001 - the test asserts there is none
                self.error.append(exc)

        self.thread = threading.Thread(target=run, daemon=True)
        self.thread.start()

    def wait(self, predicate, timeout: float = 60.0) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if predicate():
                return True
            time.sleep(0.01)
        return predicate()

    def close(self) -> None:
        self.stop.set()
        self.thread.join(timeout=30)
        self.manager.stop_executor()
        for n in (self.plant, self.controller, self.interpolator, *self.helpers):
            n.destroy_node()


@pytest.fixture
def loops():
    made: list[Loop] = []
    yield made
    for loop in made:
        loop.close()


def test_managed_loop_runs_the_session_every_step_answered(loops):
    loop = Loop()
    loops.append(loop)
    loop.start()
    assert loop.wait(lambda: loop.plant.finished), loop.manager.faults
    assert not loop.error and not loop.manager.faults
    assert loop.plant.sim.step_index == STEPS
    assert loop.controller.steps_done == STEPS + 1          # state 0..N answered, as in the graph
    assert loop.plant.sim.safety.state == SafetyState.OK
    assert loop.plant.gate.rejected_total == 0
    assert loop.interpolator.published_up_to == STEPS + 1
    # the leg tracked its circle (computed torque + RBF on the 20 %-off model)
    q = loop.plant.sim.q
    assert np.all(np.isfinite(q)) and np.max(np.abs(q - loop.manager.ls.refs[STEPS].q)) < 0.05


def test_nodes_on_sim_time_take_their_time_from_the_loop_not_from_dds(loops):
    """use_sim_time: no node of the loop subscribes to /clock; each one's
    clock reads the plant's last /clock time once the session ends."""
    loop = Loop(sim_time=True)
    loops.append(loop)
    nodes = (loop.plant, loop.controller, loop.interpolator)
    assert len(loop.manager.time_sources) == 3
    readers = {i.node_name for i in loop.plant.get_subscriptions_info_by_topic("/clock")}
    assert not readers & {n.get_name() for n in nodes}, readers
    loop.start()
    assert loop.wait(lambda: loop.plant.finished), loop.manager.faults
    every = loop.plant.p["clock_every"]
    last_ns = (loop.plant.sim.step_index // every) * every * loop.plant.period_ns
    assert last_ns > 0
    assert loop.wait(lambda: all(n.get_clock().now().nanoseconds == last_ns for n in nodes)), \
        [n.get_clock().now().nanoseconds for n in nodes]
    assert all(n.get_clock().ros_time_is_active for n in nodes)


class RaisingController(ControllerNode):
    """A law that raises at step 150 (any exception: the loop must contain it)."""

    def loop_update(self, ls) -> None:
        if ls.step == 150:
            raise Injected("law blew up at step 150")
        super().loop_update(ls)


def test_an_exception_in_a_loop_update_ends_in_safe_hold_with_the_component_named(loops):
    loop = Loop(RaisingController, duration_s=0.6)
    loops.append(loop)
    loop.start()
    assert loop.wait(lambda: loop.plant.finished)
    assert not loop.error
    s = loop.plant.sim.safety
    assert s.state == SafetyState.SAFE_HOLD
    assert "node 'controller' failed in loop_update" in s.reason and "Injected" in s.reason
    assert [e for e in s.events if e[1].startswith("safe hold")][0][0] == pytest.approx(0.150)
    # the loop went on: the plant held the leg to the end of the session
    assert loop.plant.sim.step_index == 600
    assert "controller" in loop.manager.failed


def test_an_exception_in_an_executor_callback_is_contained(loops, monkeypatch):
    """A mode whose law switch raises, and a plan whose check raises
    (MemoryError: the 14.6 TiB allocation of a waypoint at t = 2e9 s)."""
    loop = Loop(duration_s=0.0)           # until stopped
    loops.append(loop)
    loop.start()
    assert loop.wait(lambda: loop.plant.sim.step_index > 100)

    def boom(*a, **k):
        raise OverflowError("cannot convert float infinity to integer")

    monkeypatch.setattr(loop.controller.core, "select", boom)
    pub = loop.helper("mode_tester").create_publisher(ControlMode, MODE, LATCHED_QOS)
    # (a valid mode, so it passes the declarations' checks and reaches the law switch, which raises)
    pub.publish(ControlMode(law="slotine_li_rbf", parameter_names=["sl_rbf_count"], parameter_values=[10.0]))
    assert loop.wait(lambda: loop.plant.sim.safety.state == SafetyState.SAFE_HOLD)
    assert "node 'controller' failed in on_mode" in loop.plant.sim.safety.reason
    assert "OverflowError" in loop.plant.sim.safety.reason
    k = loop.plant.sim.step_index
    assert loop.wait(lambda: loop.plant.sim.step_index > k + 50)   # the loop goes on (hold torque)
    assert not loop.error

    import rehab_control.interpolator_node as interp

    def no_memory(*a, **k):
        raise MemoryError("14.6 TiB")

    monkeypatch.setattr(interp, "make_plan", no_memory)
    # (the default set's source is the circle: give its stream a plan entry so the plan is checked)
    monkeypatch.setattr(loop.interpolator.stream, "set_plan", lambda *a: None, raising=False)
    before = len(loop.manager.faults)
    plan_pub = loop.helper("plan_tester").create_publisher(ExercisePlan, PLAN, LATCHED_QOS)
    plan_pub.publish(ExercisePlan(plan_id="huge"))
    assert loop.wait(lambda: len(loop.manager.faults) > before)
    assert "node 'interpolator' failed in on_plan" in loop.manager.faults[-1]
    assert "MemoryError" in loop.manager.faults[-1]
    k = loop.plant.sim.step_index
    assert loop.wait(lambda: loop.plant.sim.step_index > k + 50)
    assert not loop.error


def test_estop_service_is_served_while_the_loop_runs(loops):
    loop = Loop(duration_s=0.0)
    loops.append(loop)
    client = loop.helper("estop_tester").create_client(StopReset, ESTOP_SERVICE)
    loop.start()
    assert loop.wait(lambda: loop.plant.sim.step_index > 100)
    future = client.call_async(StopReset.Request(requester="test", reason="managed"))
    assert loop.wait(future.done, timeout=30)
    assert future.result().success
    assert loop.plant.sim.safety.state == SafetyState.ESTOP   # in ESTOP when the answer left
    k = loop.plant.sim.step_index
    assert loop.wait(lambda: loop.plant.sim.step_index > k + 50)   # stepping on with the brakes on
    assert loop.plant.sim.command.brakes


def test_an_exception_in_idle_work_is_contained_and_the_work_dropped(loops):
    """Work the loop runs between periods (the bag's pipe, a transform due)
    that raises: named, the plant in its safe hold, the loop going on."""
    loop = Loop(duration_s=0.0)           # until stopped
    loops.append(loop)
    calls = {"n": 0}

    def flaky() -> None:
        calls["n"] += 1
        if calls["n"] == 50:
            raise Injected("idle work blew up")

    loop.manager.on_idle(flaky, loop.controller)
    loop.start()
    assert loop.wait(lambda: loop.plant.sim.safety.state == SafetyState.SAFE_HOLD)
    reason = loop.plant.sim.safety.reason
    assert "node 'controller' failed in idle work flaky" in reason and "Injected" in reason, reason
    k = loop.plant.sim.step_index
    assert loop.wait(lambda: loop.plant.sim.step_index > k + 50)   # the loop goes on (hold torque)
    assert not loop.error and calls["n"] == 50 and all(w.work is not flaky for w in loop.manager.idle)


def test_a_stall_names_the_executor_callback_that_held_the_loop():
    """Every guarded callback's time under the loop's lock is counted per
    callback; a stall (periods skipped) says which one held the lock since
    the period before, or that none did; the report carries both."""
    manager = LoopManager()

    class Node:
        def get_name(self) -> str:
            return "plant"

    def on_estop() -> str:
        time.sleep(0.003)
        return "answered"

    guarded = manager.guard(Node(), on_estop)
    before = time.monotonic_ns()
    assert guarded() == "answered"
    count, longest_ns, long_count = manager.holds["plant.on_estop"]
    assert count == 1 and longest_ns >= 3_000_000 and long_count == 1
    manager.note_stall(1234, 4_200_000, 3, before)
    manager.note_stall(1300, 1_100_000, 1, time.monotonic_ns())
    assert "step 1234: 3 period(s) skipped, 4.20 ms late; executor callback plant.on_estop held the lock 3." \
        in manager.stalls[0]
    assert manager.stalls[1].endswith("no executor callback held the lock")

    reported = {}

    class Hardware:
        def loop_report(self, values, final):
            reported.update(values)

    manager.nodes["hardware"] = Hardware()
    manager.report(final=True)
    assert reported["longest_holds"].startswith("plant.on_estop 3.") and "(1 calls, 1 over 0.5 ms)" in \
        reported["longest_holds"]
    assert reported["stalls"].count("|") == 1


class SlowFirstController(ControllerNode):
    """Its first update takes 20 ms (a session's first calls, exaggerated)."""

    def loop_update(self, ls) -> None:
        if ls.step == 0:
            time.sleep(0.02)
            self.first_done_ns = time.monotonic_ns()
        super().loop_update(ls)


def test_realtime_the_clock_starts_once_period_zero_is_done(loops, monkeypatch):
    """Period 0 carries the first calls; the ticker starts after it, so a slow
    period 0 is not 20 periods skipped (the process settings of a realtime
    loop are left out: this is the test process)."""
    import rehab_contracts.realtime as realtime

    monkeypatch.setattr(realtime, "prepare_process", lambda: [])
    monkeypatch.setattr(sys, "setswitchinterval", lambda _s: None)
    loop = Loop(SlowFirstController, duration_s=0.2)
    loops.append(loop)
    loop.manager.start_executor(loop.executor)
    loop.thread = threading.Thread(target=loop.manager.run, args=(lambda: not loop.stop.is_set(), 1_000_000),
                                   daemon=True)
    loop.thread.start()
    assert loop.wait(lambda: loop.plant.finished), loop.manager.faults
    ticker = loop.manager.ticker
    assert ticker.started_ns >= loop.controller.first_done_ns
    assert loop.plant.sim.step_index == 200 and not loop.manager.faults
