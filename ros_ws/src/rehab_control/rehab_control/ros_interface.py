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
# Time and step ids: step k of a plant running at period dt has stamp k*dt.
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

            node.declare_parameter(p.name, Parameter.Type.DOUBLE_ARRAY, p.descriptor())
            value = node.get_parameter(p.name).value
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
