"""`rehab session start`'s side of the hmi's /rehab/hmi/start_exercise: a
small rclpy client in the CLI's process (in the session's ROS domain) that
asks the hmi of a starting graph to run the exercise, as the therapist's
screen does."""
from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any


def start_exercise(request: Any, *, timeout_s: float = 30.0,
                   alive: Callable[[], bool] = lambda: True) -> tuple[bool, str]:
    """Call the service (waiting for the hmi and its robot description); (accepted, reason).
    `alive()` false (the graph ended) gives up at once."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    from rehab_contracts.topics import START_SERVICE
    from rehab_msgs.srv import StartExercise

    ctx = Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("rehab_session_cli", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    try:
        cli = node.create_client(StartExercise, START_SERVICE)
        t_end = time.monotonic() + timeout_s
        reason = "the hmi did not answer /rehab/hmi/start_exercise"
        while time.monotonic() < t_end and alive():
            if not cli.service_is_ready():
                ex.spin_once(timeout_sec=0.05)
                continue
            fut = cli.call_async(request)
            while not fut.done() and time.monotonic() < t_end and alive():
                ex.spin_once(timeout_sec=0.05)
            res = fut.result() if fut.done() else None
            if res is None:
                break
            if res.accepted or "robot description" not in res.reason:
                return bool(res.accepted), res.reason
            reason = res.reason
            time.sleep(0.1)
        return False, reason
    finally:
        ex.shutdown()
        node.destroy_node()
        ctx.try_shutdown()
