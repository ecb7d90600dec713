"""The main() of every node executable, the graph's executor, the wall clock."""
from __future__ import annotations

from collections.abc import Callable

from rclpy.clock import Clock, ClockType
from rclpy.node import Node

# Nodes run on sim time; timers that supervise the graph itself (readiness,
# lockstep timeouts) must use the wall clock, since sim time stands still
# while the graph waits.
WALL_CLOCK = Clock(clock_type=ClockType.STEADY_TIME)


def run_node(factory: Callable[[], Node], args: list[str] | None = None, *,
             done: Callable[[Node], bool] | None = None, linger_s: float = 0.0,
             drain: Callable[[Node], bool] | None = None, on_exit: Callable[[Node], None] | None = None) -> int:
    """Create the node, spin it until Ctrl-C/SIGTERM (or `done(node)`), and
    shut down cleanly.

    - `done`: the node asks to end (the plant after its duration);
    - `linger_s`: keep spinning this long after `done` so reliable
      subscribers take the last messages;
    - `drain`: after a stop signal, keep spinning while it returns True (the
      recorder empties its queues); then `on_exit` (close files).
    A ValueError from the factory (an invalid parameter) exits with code 2
    and a one-line message. With REHAB_PROFILE_DIR set, the spin runs under
    cProfile and the stats go to <dir>/<node>.prof.

    The executor is rclpy's EventsExecutor (REHAB_EXECUTOR=events, the
    default): measured here it costs a third of the CPU per message of the
    SingleThreadedExecutor (`rehab bench --loop` prints both), which is what
    lets the lockstep graph reach real time on two cores.
    REHAB_EXECUTOR=single selects the SingleThreadedExecutor.
    """
    import os
    import signal
    import time as _time

    import rclpy
    from rclpy.signals import SignalHandlerOptions

    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = {"flag": False}

    def on_signal(signum, frame):  # noqa: ARG001
        stop["flag"] = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    node = None
    code = 0
    profile = None
    try:
        node = factory()
        executor = make_executor()
        executor.add_node(node)
        if os.environ.get("REHAB_PROFILE_DIR"):
            import cProfile

            profile = cProfile.Profile()
            profile.enable()
        while rclpy.ok() and not stop["flag"] and not (done is not None and done(node)):
            executor.spin_once(timeout_sec=0.1)
        if not stop["flag"] and linger_s > 0:
            end = _time.monotonic() + linger_s
            while rclpy.ok() and not stop["flag"] and _time.monotonic() < end:
                executor.spin_once(timeout_sec=0.05)
        if drain is not None:
            end = _time.monotonic() + 30.0
            while rclpy.ok() and drain(node) and _time.monotonic() < end:
                executor.spin_once(timeout_sec=0.05)
    except ValueError as exc:  # invalid configuration: refuse to start
        print(f"{getattr(node, 'get_name', lambda: 'node')() if node else 'node'}: {exc}", flush=True)
        code = 2
    except FileExistsError as exc:
        print(f"{exc}", flush=True)
        code = 2
    finally:
        if profile is not None and node is not None:
            profile.disable()
            profile.dump_stats(os.path.join(os.environ["REHAB_PROFILE_DIR"], f"{node.get_name()}.prof"))
        if node is not None:
            if on_exit is not None:
                on_exit(node)
            import resource

            ru = resource.getrusage(resource.RUSAGE_SELF)
            node.get_logger().info(f"exit: cpu user {ru.ru_utime:.2f} s, system {ru.ru_stime:.2f} s, "
                                   f"max rss {ru.ru_maxrss / 1024:.0f} MiB")
            node.destroy_node()
        rclpy.try_shutdown()
    return code


def make_executor(kind: str | None = None):
    """The graph's executor: 'events' (default) or 'single' (REHAB_EXECUTOR)."""
    import os

    kind = kind or os.environ.get("REHAB_EXECUTOR", "events")
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    if kind == "single":
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor()
    raise ValueError(f"REHAB_EXECUTOR must be 'events' or 'single', not {kind!r}")
