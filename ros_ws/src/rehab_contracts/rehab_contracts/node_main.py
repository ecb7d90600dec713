"""The main() of every node executable and of the container, the graph's
executor, the wall clock.

:func:`run_nodes` spins one or more nodes of one process until Ctrl-C,
SIGTERM or SIGHUP, or until a node's session is done, and shuts down
cleanly: it lingers, lets nodes drain, closes them, destroys them. With a
:class:`~rehab_contracts.loop_manager.LoopManager` (a container whose nodes
form the loop) the main thread runs the loop's periods and the executor
spins in a thread of its own.
"""
from __future__ import annotations

import os
import signal
import time
from collections.abc import Callable, Sequence
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from rehab_contracts.parent_watch import die_with_parent, parent_gone

# Nodes run on sim time; timers that supervise the graph itself (readiness,
# lockstep timeouts) must use the wall clock, since sim time stands still
# while the graph waits.
WALL_CLOCK = Clock(clock_type=ClockType.STEADY_TIME)

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
#: a realtime node's executor gets a turn at least every this many periods, time left or not
EXECUTOR_AT_LEAST = 10


def make_executor(kind: str | None = None):
    """The graph's executor: 'events' (default) or 'single' (REHAB_EXECUTOR).

    rclpy's EventsExecutor costs a third of the CPU per message of the
    SingleThreadedExecutor here (`rehab bench` prints both)."""
    kind = kind or os.environ.get("REHAB_EXECUTOR", "events")
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    if kind == "single":
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor()
    raise ValueError(f"REHAB_EXECUTOR must be 'events' or 'single', not {kind!r}")


def _hook(node: Node, name: str, default: Any) -> Any:
    fn = getattr(node, name, None)
    return fn() if callable(fn) else default


def run_nodes(factories: Sequence[Callable[[], Node]], args: list[str] | None = None, *, bus: Any = None,
              done: Callable[[Node], bool] | None = None, linger_s: float | None = None,
              drain: Callable[[Node], bool] | None = None, on_exit: Callable[[Node], None] | None = None) -> int:
    """Create the nodes (inside `bus`, a LoopManager, when given), spin them
    (the manager: run the loop), shut down.

    A node's session hooks (RehabNode: ``session_done``, ``linger_s``,
    ``stopping``, ``draining``, ``close``) say when to end and how; `done`, `linger_s`,
    `drain`, `on_exit` override them for a single-node main. A ValueError
    or FileExistsError from a factory (an invalid parameter, an existing
    bag) exits with code 2 and a one-line message. With REHAB_PROFILE_DIR
    set, the spin runs under cProfile (<dir>/<first node>.prof).
    """
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = {"flag": False}

    def on_signal(signum, frame):  # noqa: ARG001
        stop["flag"] = True

    for sig in STOP_SIGNALS:
        signal.signal(sig, on_signal)
    die_with_parent()   # a session's node stops (safe state, bag closed) when its runner dies
    nodes: list[Node] = []
    code = 0
    profile = None
    executor = None
    try:
        if bus is not None:
            with bus:
                nodes.extend(f() for f in factories)
            bus.finalize(nodes)
        else:
            nodes.extend(f() for f in factories)
        executor = make_executor()
        for n in nodes:
            executor.add_node(n)
        if os.environ.get("REHAB_PROFILE_DIR"):
            import cProfile

            profile = cProfile.Profile()
            profile.enable()

        def is_done() -> bool:
            if done is not None:
                return any(done(n) for n in nodes)
            return any(_hook(n, "session_done", False) for n in nodes)

        def spin(timeout: float) -> None:
            if bus is not None:
                time.sleep(timeout)       # the executor spins in its own thread
            else:
                executor.spin_once(timeout_sec=timeout)

        periodic = [p for p in (_hook(n, "take_periodic", None) for n in nodes) if p is not None]
        if bus is not None:
            _managed_loop(bus, executor, periodic[0][0] if periodic else None,
                          lambda: not stop["flag"] and not is_done())
        elif periodic:
            _realtime_loop(nodes, executor, periodic[0], lambda: not stop["flag"] and not is_done())
        n = 0
        while not stop["flag"] and not is_done():
            spin(0.1 if bus is None else 0.01)
            n += 1
            if not n % 64 and not rclpy.ok():   # rclpy.ok() costs tens of µs: not every spin
                break
        if stop["flag"]:
            _stopping(nodes, bus)
        _wind_down(nodes, stop, spin, linger_s, drain)
    except (ValueError, FileExistsError) as exc:  # invalid configuration: refuse to start
        print(f"{exc}" if len(factories) > 1 else f"{getattr(factories[0], '__name__', 'node')}: {exc}", flush=True)
        code = 2
    finally:
        if profile is not None and nodes:
            profile.disable()
            profile.dump_stats(os.path.join(os.environ["REHAB_PROFILE_DIR"], f"{nodes[0].get_name()}.prof"))
        if bus is not None:
            bus.stop_executor()
        import resource

        ru = resource.getrusage(resource.RUSAGE_SELF)
        for n in nodes:
            try:
                if on_exit is not None:
                    on_exit(n)
                else:
                    _hook(n, "close", None)
            finally:
                n.get_logger().info(f"exit: cpu user {ru.ru_utime:.2f} s, system {ru.ru_stime:.2f} s, "
                                    f"max rss {ru.ru_maxrss / 1024:.0f} MiB (process)")
                n.destroy_node()
        rclpy.try_shutdown()
    return code


def _realtime_loop(nodes: Sequence[Node], executor: Any, periodic: tuple[int, Callable[[int], None]],
                   running: Callable[[], bool]) -> None:
    """A periodic node's period kept by this loop (rehab_contracts.realtime):
    tick, serve the executor with what is left."""
    from rehab_contracts.realtime import Ticker, prepare_process

    period_ns, tick = periodic
    notes = prepare_process()
    nodes[0].get_logger().info(f"realtime loop at {1e9 / period_ns:g} Hz: {', '.join(notes)}")
    ticker = Ticker(period_ns)
    spins, spin_max_ns = 0, 0    # the executor's turns (counted, not kept: the loop may run for hours)
    ticker.start()
    margin_s = ticker.spin_s + 0.0003   # an idle spin_once costs ~0.1 ms here
    since = 0                           # periods since the executor's last turn
    while running():
        tick(ticker.wait())
        since += 1
        # in the time left of a period; at least every EXECUTOR_AT_LEAST periods even without it, so that
        # an overrun loop still serves the e-stop and reset (once, 5.5 s late: a starved executor)
        if ticker.remaining_s() > margin_s or since >= EXECUTOR_AT_LEAST:
            since = 0
            t_spin = time.monotonic_ns()
            executor.spin_once(timeout_sec=0.0)
            spins, spin_max_ns = spins + 1, max(spin_max_ns, time.monotonic_ns() - t_spin)
    nodes[0].get_logger().info(
        f"realtime loop: {ticker.periods} periods, {ticker.late} late (> {ticker.late_tolerance_ns / 1e3:.0f} us), "
        f"{ticker.skipped} skipped, worst {ticker.worst_late_ns / 1e3:.0f} us late; "
        f"executor turns {spins}, longest {spin_max_ns / 1e3:.0f} us")


def _managed_loop(bus: Any, executor: Any, period_ns: int | None, running: Callable[[], bool]) -> None:
    """The loop manager's periods in this thread, the executor in its own."""
    import rclpy

    checks = {"n": 0}

    def still() -> bool:
        # every 16th period (the plant's own end is checked by the loop each period): the nodes' hooks,
        # and rclpy.ok() (tens of µs) every 64th
        checks["n"] += 1
        n = checks["n"]
        return bool(n & 15) or (running() and bool(n & 63 or rclpy.ok()))

    bus.start_executor(executor)
    bus.run(still, period_ns)


def _wind_down(nodes: Sequence[Node], stop: dict[str, bool], spin: Callable[[float], None],
               linger_s: float | None, drain: Callable[[Node], bool] | None) -> None:
    """After the session: linger (a finished session's last messages reach
    their readers), then spin while any node still drains (at most 30 s)."""
    import rclpy

    lingering = linger_s if linger_s is not None else max([getattr(n, "linger_s", 0.0) for n in nodes] + [0.0])
    if not stop["flag"] and lingering > 0:
        end = time.monotonic() + lingering
        while rclpy.ok() and not stop["flag"] and time.monotonic() < end:
            spin(0.05)

    def is_draining() -> bool:
        if drain is not None:
            return any(drain(n) for n in nodes)
        return any([_hook(n, "draining", False) for n in nodes])   # every node's hook, each time

    end = time.monotonic() + 30.0
    while rclpy.ok() and is_draining() and time.monotonic() < end:
        spin(0.05)


def _stopping(nodes: Sequence[Node], bus: Any) -> None:
    """Stopped mid-session: the loop goes quiet, so what is queued drains
    (managed: between two periods, under the loop's lock)."""
    if parent_gone() and nodes:
        nodes[0].get_logger().warning("the session's runner is gone: stopping in the safe state")
    for node in nodes:
        if bus is not None:
            with bus.lock:
                _hook(node, "stopping", None)
        else:
            _hook(node, "stopping", None)


def run_node(factory: Callable[[], Node], args: list[str] | None = None, **kwargs: Any) -> int:
    """The main() of a node executable: :func:`run_nodes` with one node."""
    return run_nodes([factory], args, **kwargs)
