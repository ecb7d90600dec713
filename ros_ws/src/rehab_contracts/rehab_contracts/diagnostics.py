"""Diagnostics: rejected input and faults on /diagnostics and the log."""
from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

from builtin_interfaces.msg import Time as TimeMsg
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node

from rehab_contracts.qos import DIAGNOSTICS_QOS
from rehab_contracts.topics import DIAGNOSTICS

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
