"""Loop latency statistics: state published -> its command accepted [µs]."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class LatencyStats:
    cap: int = 1_000_000
    values_ns: list[int] = field(default_factory=list)

    def add(self, ns: int) -> None:
        if len(self.values_ns) < self.cap:
            self.values_ns.append(ns)

    def summary(self) -> dict[str, str]:
        if not self.values_ns:
            return {}
        a = np.asarray(self.values_ns, dtype=float) * 1e-3
        p50, p99, p999 = np.percentile(a, [50, 99, 99.9])
        return {"latency_us_p50": f"{p50:.1f}", "latency_us_p99": f"{p99:.1f}", "latency_us_p999": f"{p999:.1f}",
                "latency_samples": str(a.size)}
