"""A process that plays an outside party against a running session (the bench):

    python -m rehab_tools.bench.probe reader --seconds S
        an outside DDS reader of /joint_states until the session ends (at most S seconds);
        prints {"received": n}
    python -m rehab_tools.bench.probe estop --after-step N
        once the plant is at step N, call /rehab/emergency_stop and time the answer (the plant
        answers once it is in ESTOP); prints {"stop_step", "estop_ms"}

Run with the session's environment (rehab_tools.isolation.isolated_env).
"""
from __future__ import annotations

import argparse
import json
import time


def main(argv: list[str] | None = None) -> int:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState

    from rehab_contracts.qos import LOOP_QOS, NEWEST_QOS
    from rehab_contracts.stamps import step_of
    from rehab_contracts.topics import ESTOP_SERVICE, JOINT_STATES
    from rehab_msgs.srv import StopReset

    ap = argparse.ArgumentParser(prog="probe")
    ap.add_argument("what", choices=("reader", "estop"))
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--after-step", type=int, default=2000)
    ap.add_argument("--timeout", type=float, default=120.0)
    a = ap.parse_args(argv)
    rclpy.init()
    node = rclpy.create_node(f"bench_{a.what}")
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    got = {"n": 0, "step": -1, "last": time.monotonic()}

    def on_state(msg: JointState) -> None:
        got["n"] += 1
        got["step"] = step_of(msg.header.stamp, 1000.0)
        got["last"] = time.monotonic()

    # estop: only the newest state (best effort, depth 1), so the answer is not queued behind a backlog
    # of states in this process; reader: every state, reliably, as the recorder would take them
    qos = LOOP_QOS if a.what == "reader" else NEWEST_QOS
    node.create_subscription(JointState, JOINT_STATES, on_state, qos)
    out: dict = {}
    end = time.monotonic() + (a.seconds if a.what == "reader" else a.timeout)
    if a.what == "estop":
        client = node.create_client(StopReset, ESTOP_SERVICE)
        while time.monotonic() < end and (got["step"] < a.after_step or not client.service_is_ready()):
            ex.spin_once(timeout_sec=0.01)
        t0, wall0 = time.perf_counter(), time.time()
        future = client.call_async(StopReset.Request(requester="bench", reason="estop latency"))
        while time.monotonic() < end and not future.done():
            ex.spin_once(timeout_sec=0.001)
        out = {"stop_step": got["step"], "called_at": wall0,
               "estop_ms": (time.perf_counter() - t0) * 1e3 if future.done() else None}
    else:
        while time.monotonic() < end and not (got["n"] and time.monotonic() - got["last"] > 2.0):
            ex.spin_once(timeout_sec=0.05)     # until the session has ended (2 s without a state)
        out = {"received": got["n"]}
    print(json.dumps(out), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
