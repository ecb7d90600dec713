"""A process that plays a tester against a running session (tests/graph/test_faults.py):

    fault_agent.py flood --after-step N --seconds S [--until-step U]   a second commander: once
        the plant is at step N, publish well-formed commands with the right step ids for S seconds
        or until the plant is at step U (on every /joint_states and every millisecond), then print
        {"sent": ..., "first_step", "last_step", "acked"}
    fault_agent.py estop --after-step N --hold S      call /rehab/emergency_stop once the plant
        is at step N, hold S seconds of simulated time (the lockstep loop goes on stepping with
        the brakes on), call /rehab/reset; print {"stop_step", "reset_step"}

    fault_agent.py impersonate --after-step N --seconds S   the holder's name and claim copied: on
        every /joint_states k, commands for steps k+1..k+8; print {"sent": ...}
    fault_agent.py flood-random --after-step N --seconds S --rate R [--estop-after E] [--until-step U]
        a foreign commander sending R commands per second with random step ids (a reliable keep-all
        writer: none lost on the way, so the plant must count every one) for S seconds or until the
        plant is at step U; E seconds into it, an emergency stop; print {"sent": ..., "rate": ...,
        "stop_step": ...}
    fault_agent.py bad-input --after-step N   once the plant is at step N, publish on /rehab/mode
        slotine_li_rbf with sl_rbf_count = inf, then a mode with kp NaN, and on /rehab/plan a
        pan2013-style plan with a waypoint at t = 2e9 s (tests/graph/test_fault_matrix.py);
        print {"mode_step", "plan_step", "modes": 2, "plans": 1}

Run with the session's environment (its ROS_DOMAIN_ID and DDS profile).
"""
from __future__ import annotations

import argparse
import json
import sys
import time

import rclpy
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState

from rehab_contracts.qos import LOOP_QOS, NEWEST_QOS
from rehab_contracts.stamps import step_of
from rehab_contracts.topics import COMMAND, ESTOP_SERVICE, JOINT_STATES, MODE, PLAN, RESET_SERVICE
from rehab_msgs.msg import ControlMode, EffortCommand, ExercisePlan
from rehab_msgs.srv import StopReset

RATE = 1000.0
IMPOSTOR_LAW = "impostor"     # the law field of the impostor's commands (the bag tells them apart by it)


def impersonate(node, ex, a: argparse.Namespace, step, out: dict) -> None:
    """The holder's name and claim copied: on every state k, commands for steps k+1..k+8."""
    pub = node.create_publisher(EffortCommand, COMMAND, LOOP_QOS)
    sent = {"n": 0, "on": True}

    def ahead(s: JointState) -> None:
        if not sent["on"]:
            return
        k = step_of(s.header.stamp, RATE)
        for j in range(k + 1, k + 9):
            c = EffortCommand(commander="controller", claim=1, law=IMPOSTOR_LAW)
            c.header.stamp = s.header.stamp
            c.step = j
            c.name = list(s.name)
            c.effort = [e + a.offset_nm for e in s.effort]
            pub.publish(c)
            sent["n"] += 1

    node.create_subscription(JointState, JOINT_STATES, ahead, LOOP_QOS)
    end = time.monotonic() + a.seconds
    while time.monotonic() < end:
        ex.spin_once(timeout_sec=0.001)
    sent["on"] = False
    out.update(sent=sent["n"], last_step=step())
    # every command in the plant's reader before this process goes (a writer's unacknowledged samples die
    # with it: they could never be counted), a condition with a generous timeout
    out["acked"] = bool(pub.wait_for_all_acked(Duration(seconds=30)))


def stop_and_reset(node, a: argparse.Namespace, spin_until, step, out: dict) -> None:
    """An e-stop, `a.hold` seconds of simulated time held, a reset."""
    stop = node.create_client(StopReset, ESTOP_SERVICE)
    reset = node.create_client(StopReset, RESET_SERVICE)
    assert spin_until(lambda: stop.service_is_ready() and reset.service_is_ready(), 10.0)
    t0 = time.time()
    fut = stop.call_async(StopReset.Request(requester="fault_agent", reason="test: stop"))
    out["stop_step"], out["stop_wall"] = step(), t0
    assert spin_until(fut.done, 10.0) and fut.result().success
    out["stop_rtt_ms"] = (time.time() - t0) * 1e3
    assert spin_until(lambda: step() >= out["stop_step"] + a.hold * RATE, a.timeout)
    out["reset_step"] = step()
    t0 = time.time()
    fut = reset.call_async(StopReset.Request(requester="fault_agent", reason="test: reset"))
    assert spin_until(fut.done, 10.0) and fut.result().success
    out["reset_rtt_ms"] = (time.time() - t0) * 1e3
    out["reset_answer"] = fut.result().message


def send_bad_input(node, spin_until, step, out: dict) -> None:
    """Two bad modes and a bad plan, each well-formed on the wire (issue 20's inputs)."""
    from builtin_interfaces.msg import Duration as Span
    from diagnostic_msgs.msg import DiagnosticArray
    from trajectory_msgs.msg import JointTrajectoryPoint

    from rehab_contracts.qos import DIAGNOSTICS_QOS, LATCHED_QOS
    from rehab_contracts.topics import DIAGNOSTICS

    rejected = {"modes": 0}

    def on_diag(m: DiagnosticArray) -> None:
        rejected["modes"] += sum(1 for s in m.status if s.name.endswith("rejected mode"))

    node.create_subscription(DiagnosticArray, DIAGNOSTICS, on_diag, DIAGNOSTICS_QOS)
    modes = node.create_publisher(ControlMode, MODE, LATCHED_QOS)
    plans = node.create_publisher(ExercisePlan, PLAN, LATCHED_QOS)
    names = list(node_state_names(spin_until, node))
    # the controller's and the interpolator's readers matched (not only the recorder's): a latched
    # writer keeps its last message only, and a reader matched later would get the second mode alone
    assert spin_until(lambda: matched(node, MODE, "controller") and matched(node, PLAN, "interpolator")
                      and modes.get_subscription_count() >= 2 and plans.get_subscription_count() >= 2, 20.0)
    out["mode_step"] = step()
    modes.publish(ControlMode(law="slotine_li_rbf", parameter_names=["sl_rbf_count"],
                              parameter_values=[float("inf")]))
    # the second only once the first is answered: a latched reader keeps one message, and a busy
    # controller would take the second alone (the first replaced, never applied, never reported)
    out["first_mode_answered"] = spin_until(lambda: rejected["modes"] >= 1, 20.0)
    modes.publish(ControlMode(law="computed_torque_rbf", joint_names=names, kp=[float("nan")] * len(names)))
    out["plan_step"] = step()
    far = JointTrajectoryPoint(positions=[0.0] * len(names), time_from_start=Span(sec=2_000_000_000))
    near = JointTrajectoryPoint(positions=[0.0] * len(names), time_from_start=Span(sec=1))
    plans.publish(ExercisePlan(plan_id="matrix_far_waypoint", method="lspb", joint_names=names,
                               waypoints=[near, far], repetitions=1))
    assert modes.wait_for_all_acked(Duration(seconds=20)) and plans.wait_for_all_acked(Duration(seconds=20))
    out.update(modes=2, plans=1)


def matched(node, topic: str, reader: str) -> bool:
    """Whether node `reader` subscribes to `topic` (in the graph this process discovered)."""
    return any(i.node_name == reader for i in node.get_subscriptions_info_by_topic(topic))


def node_state_names(spin_until, node) -> list[str]:
    """The plant's joint names, from one /joint_states."""
    got: dict = {}
    sub = node.create_subscription(JointState, JOINT_STATES, lambda m: got.setdefault("names", list(m.name)),
                                   LOOP_QOS)
    assert spin_until(lambda: "names" in got, 20.0)
    node.destroy_subscription(sub)
    return got["names"]


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("what", choices=("flood", "estop", "impersonate", "flood-random", "bad-input"))
    ap.add_argument("--rate", type=float, default=5000.0)
    ap.add_argument("--estop-after", type=float, default=-1.0)
    ap.add_argument("--after-step", type=int, default=1000)
    ap.add_argument("--seconds", type=float, default=2.0)
    ap.add_argument("--until-step", type=int, default=-1)
    ap.add_argument("--hold", type=float, default=2.5)
    ap.add_argument("--offset-nm", type=float, default=10.0)
    ap.add_argument("--timeout", type=float, default=60.0)
    a = ap.parse_args(argv)
    rclpy.init()
    node = rclpy.create_node(f"fault_agent_{a.what.replace('-', '_')}")
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    last: dict = {"state": None}
    # the newest state only (best effort, depth 1): a lockstep loop runs faster than real time, and a reader
    # that takes every state falls behind it on a loaded machine (its "now" would lag by seconds)
    node.create_subscription(JointState, JOINT_STATES, lambda m: last.__setitem__("state", m), NEWEST_QOS)

    def step() -> int:
        s = last["state"]
        return -1 if s is None else step_of(s.header.stamp, RATE)

    def spin_until(pred, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end and not pred():
            ex.spin_once(timeout_sec=0.005)
        return pred()

    out: dict = {}
    try:
        if not spin_until(lambda: step() >= a.after_step, a.timeout):
            print(json.dumps({"error": f"plant not at step {a.after_step} within {a.timeout} s (at {step()})"}))
            return 1
        if a.what == "flood":
            pub = node.create_publisher(EffortCommand, COMMAND, LOOP_QOS)
            sent = {"n": 0, "on": True}
            out["first_step"] = step()

            def send(msg: JointState | None = None) -> None:
                s = msg if msg is not None else last["state"]
                if not sent["on"]:
                    return
                c = EffortCommand(commander="intruder", claim=1, law="intruder")
                c.header.stamp = s.header.stamp
                c.step = step_of(s.header.stamp, RATE)
                c.name = list(s.name)
                c.effort = [e + a.offset_nm for e in s.effort]   # plausible: near what is applied
                pub.publish(c)
                sent["n"] += 1

            node.create_subscription(JointState, JOINT_STATES, send, NEWEST_QOS)
            node.create_timer(0.001, send)
            end = time.monotonic() + a.seconds
            while time.monotonic() < end and (a.until_step < 0 or step() < a.until_step):
                ex.spin_once(timeout_sec=0.001)
            sent["on"] = False
            out.update(sent=sent["n"], last_step=step())
            out["acked"] = bool(pub.wait_for_all_acked(Duration(seconds=30)))   # the last ones delivered
        elif a.what == "impersonate":
            impersonate(node, ex, a, step, out)
        elif a.what == "flood-random":
            import random

            from rclpy.qos import HistoryPolicy

            keep_all = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=LOOP_QOS.reliability,
                                  durability=LOOP_QOS.durability)
            pub = node.create_publisher(EffortCommand, COMMAND, keep_all)
            stop = node.create_client(StopReset, ESTOP_SERVICE)
            rng = random.Random(7)
            names = list(last["state"].name)
            n, failed, t0 = 0, 0, time.monotonic()
            fut = None
            end = t0 + a.seconds
            while (now := time.monotonic()) < end and (a.until_step < 0 or step() < a.until_step
                                                       or (a.estop_after >= 0 and fut is None)):
                due = int((now - t0) * a.rate)
                while n + failed < due:
                    c = EffortCommand(commander="intruder", claim=rng.randrange(1, 5), law="flood")
                    c.step = rng.randrange(0, 1 << 31)
                    c.name = names
                    c.effort = [rng.uniform(-50.0, 50.0) for _ in names]
                    try:
                        pub.publish(c)
                        n += 1
                    except Exception:  # noqa: BLE001 - the reader's queue full past the writer's blocking time
                        failed += 1
                if fut is None and 0 <= a.estop_after <= now - t0:
                    fut = stop.call_async(StopReset.Request(requester="fault_agent", reason="test: stop in a flood"))
                    out["stop_step"] = step()
                ex.spin_once(timeout_sec=0.0005)
            out.update(sent=n, failed=failed, rate=n / max(1e-9, time.monotonic() - t0), last_step=step())
            assert a.estop_after < 0 or fut is not None
            if fut is not None:
                assert spin_until(fut.done, 20.0) and fut.result().success
            out["acked"] = bool(pub.wait_for_all_acked(Duration(seconds=30)))   # the last ones delivered
        elif a.what == "bad-input":
            send_bad_input(node, spin_until, step, out)
        else:
            stop_and_reset(node, a, spin_until, step, out)
        print(json.dumps(out), flush=True)
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
