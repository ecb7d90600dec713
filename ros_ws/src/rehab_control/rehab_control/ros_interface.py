"""What every node of the graph shares: topic names, QoS, step ids,
parameter declaration and diagnostics.

This is the one rclpy-dependent helper module; the laws, interpolators and
models in ``core/`` never import it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Sequence

from builtin_interfaces.msg import Time as TimeMsg
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# --------------------------------------------------------------------------
# Topics
JOINT_STATES = "/joint_states"
COMMAND = "/rehab/command"
REFERENCE = "/rehab/reference"
PSTIL = "/rehab/pstil"
MODE = "/rehab/mode"
PLAN = "/rehab/plan"
SAFETY = "/rehab/safety"
INTERACTION = "/rehab/interaction"
PATIENT_EFFORT = "/rehab/patient/effort"
WRENCH_PREFIX = "/rehab/wrench/"
DIAGNOSTICS = "/diagnostics"
ROBOT_DESCRIPTION = "/robot_description"
CLOCK = "/clock"

# Services
ESTOP_SERVICE = "/rehab/emergency_stop"
RESET_SERVICE = "/rehab/reset"
TARE_SERVICE = "/rehab/tare"

# --------------------------------------------------------------------------
# QoS. The loop topics are reliable with a deep history so that the
# recorder, which is never waited for, can fall up to `LOOP_DEPTH` steps
# behind without losing a message.
LOOP_DEPTH = 2000
LOOP_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=LOOP_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
# Latched configuration: a late joiner gets the last value (mode, plan, URDF).
LATCHED_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
SAFETY_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=50,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
DIAGNOSTICS_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=500,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)


# --------------------------------------------------------------------------
# Time and step ids. Nodes run on sim time; timers that supervise the graph
# itself (readiness, lockstep timeouts) must use the wall clock, since sim
# time stands still while the graph waits.
WALL_CLOCK = Clock(clock_type=ClockType.STEADY_TIME)

# Step k of a plant running at period dt has stamp k*dt.
def stamp_to_ns(stamp: TimeMsg) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def ns_to_stamp(ns: int) -> TimeMsg:
    return TimeMsg(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def period_ns(rate_hz: float) -> int:
    return int(round(1e9 / rate_hz))


def step_of(stamp: TimeMsg, rate_hz: float) -> int:
    """Step id of a plant stamp (the plant stamps step k with k * period)."""
    return int(round(stamp_to_ns(stamp) / period_ns(rate_hz)))


# --------------------------------------------------------------------------
# Parameters, declared up front from one table per node.
@dataclass(frozen=True)
class Param:
    """One node parameter: default, meaning, and (for numbers) its range."""

    name: str
    default: Any
    description: str
    min: float | None = None
    max: float | None = None
    read_only: bool = False
    choices: tuple[str, ...] = ()

    def descriptor(self) -> ParameterDescriptor:
        d = ParameterDescriptor(description=self.description, read_only=self.read_only)
        if self.choices:
            d.additional_constraints = "one of: " + ", ".join(self.choices)
        if self.min is not None and self.max is not None and not isinstance(self.default, list):
            if isinstance(self.default, bool):
                pass
            elif isinstance(self.default, int):
                d.integer_range = [IntegerRange(from_value=int(self.min), to_value=int(self.max), step=0)]
            elif isinstance(self.default, float):
                d.floating_point_range = [
                    FloatingPointRange(from_value=float(self.min), to_value=float(self.max), step=0.0)
                ]
        return d

    def check(self, value: Any) -> str | None:
        """Reason why `value` is not acceptable, or None."""
        values = value if isinstance(value, (list, tuple)) else [value]
        if self.choices and any(v not in self.choices for v in values):
            return f"{self.name}={value!r} is not one of {list(self.choices)}"
        for v in values:
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                continue
            if not math.isfinite(v):
                return f"{self.name}={value!r} is not finite"
            if self.min is not None and v < self.min:
                return f"{self.name}={value!r} is below its minimum {self.min}"
            if self.max is not None and v > self.max:
                return f"{self.name}={value!r} is above its maximum {self.max}"
        return None


def declare_parameters(node: Node, params: Sequence[Param]) -> dict[str, Any]:
    """Declare every parameter of `params` and return their values.

    Values given at start-up (``--ros-args -p`` or a params file) that are out
    of range raise ValueError with the parameter's name: a node refuses to
    start with an invalid configuration rather than run with a silent default.
    """
    values: dict[str, Any] = {}
    for p in params:
        default = p.default
        if isinstance(default, list) and not default:
            # An empty list has no type for rclpy: declare its type explicitly.
            from rclpy.parameter import Parameter

            from rclpy.exceptions import ParameterUninitializedException

            node.declare_parameter(p.name, Parameter.Type.DOUBLE_ARRAY, p.descriptor())
            try:
                value = node.get_parameter(p.name).value
            except ParameterUninitializedException:  # declared by type only and not given: empty
                value = None
            value = [] if value is None else list(value)
        else:
            # Descriptor ranges are enforced by rclpy at declare time too; check
            # ourselves first for a clearer message.
            node.declare_parameter(p.name, default, ParameterDescriptor(
                description=p.description, read_only=p.read_only,
                additional_constraints=p.descriptor().additional_constraints,
                dynamic_typing=isinstance(default, list)))
            value = node.get_parameter(p.name).value
            if isinstance(value, (list, tuple)) or hasattr(value, "tolist"):
                value = list(value)
        reason = p.check(value)
        if reason:
            raise ValueError(f"parameter {reason}")
        values[p.name] = value
    return values


def parameter_guard(params: Sequence[Param], on_change: Callable[[dict[str, Any]], str | None] | None = None):
    """An on-set-parameters callback that rejects out-of-range values with a
    reason (shown by ``ros2 param set``) and hands accepted ones to
    `on_change` (which may itself return a rejection reason)."""
    table = {p.name: p for p in params}

    def callback(parameters) -> SetParametersResult:
        changes: dict[str, Any] = {}
        for prm in parameters:
            spec = table.get(prm.name)
            if spec is None:
                continue
            if spec.read_only:
                return SetParametersResult(successful=False, reason=f"{prm.name} is read-only")
            value = prm.value
            if hasattr(value, "tolist"):
                value = value.tolist()
            reason = spec.check(value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
            changes[prm.name] = value
        if on_change is not None and changes:
            reason = on_change(changes)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    return callback


# --------------------------------------------------------------------------
# Diagnostics
OK = DiagnosticStatus.OK
WARN = DiagnosticStatus.WARN
ERROR = DiagnosticStatus.ERROR


@dataclass
class Diagnostics:
    """Publishes rejected input and faults on /diagnostics and the log.

    WARN: an input was rejected and the node went on safely.
    ERROR: a fault (watchdog, emergency stop, timeouts): the runner fails the
    session when it finds one in the bag.
    """

    node: Node
    hardware_id: str = ""
    counts: dict[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self._pub = self.node.create_publisher(DiagnosticArray, DIAGNOSTICS, DIAGNOSTICS_QOS)
        self._name = f"{self.node.get_name()}"

    def report(self, level: int, what: str, message: str, stamp: TimeMsg | None = None,
               values: dict[str, Any] | None = None, log: bool = True) -> None:
        self.counts[what] = self.counts.get(what, 0) + 1
        status = DiagnosticStatus(
            level=bytes([level]) if isinstance(level, int) else level,
            name=f"{self._name}: {what}",
            message=message,
            hardware_id=self.hardware_id,
            values=[KeyValue(key=str(k), value=str(v)) for k, v in (values or {}).items()]
            + [KeyValue(key="count", value=str(self.counts[what]))],
        )
        arr = DiagnosticArray(status=[status])
        if stamp is not None:
            arr.header.stamp = stamp
        else:
            arr.header.stamp = self.node.get_clock().now().to_msg()
        self._pub.publish(arr)
        if log:
            logger = self.node.get_logger()
            text = f"{what}: {message}"
            if level == ERROR:
                logger.error(text)
            elif level == WARN:
                # Throttle repeated warnings in the log; every one is on /diagnostics.
                n = self.counts[what]
                if n <= 5 or n % 1000 == 0:
                    logger.warning(text + (f" (x{n})" if n > 1 else ""))
            else:
                logger.info(text)


def check_vector(values: Iterable[float], n: int, what: str) -> str | None:
    """Reason why `values` is not a finite vector of length n, or None."""
    vals = list(values)
    if len(vals) != n:
        return f"{what}: expected {n} values, got {len(vals)}"
    bad = [i for i, v in enumerate(vals) if not math.isfinite(v)]
    if bad:
        return f"{what}: non-finite value at index {bad}"
    return None


def message_class(msgtype: str):
    """'pkg/msg/Type' -> the Python message class (rosidl_runtime_py's
    get_message, which has no wheel here)."""
    import importlib

    parts = msgtype.split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3:
        raise ValueError(f"not a message type name: {msgtype!r}")
    pkg, kind, name = parts
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


# --------------------------------------------------------------------------
# The main() of every node executable.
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
