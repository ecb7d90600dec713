"""The reference's lifecycle on the plant's safety events (no rclpy).

While the plant is in safe hold or emergency stop the reference holds (the
last reference, at rest, method HOLD) and the stream's own time stands still.
On reset it restarts from where the limb is: the stream goes on from the
time it stopped at, and the difference between the limb's position and the
stream at that moment fades out with a quintic blend (zero velocity and
acceleration at both ends) over ``resume_blend_s``, so a stop of any length
resumes without a jump in the reference or its derivatives. The plant ramps
the torque back in at the same time (safety_layer's ``reset_ramp_s``).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rehab_contracts.codes import Method
from rehab_control.core.reference_sample import ReferenceSample
from rehab_control.core.reference_stream import ReferenceStream


def quintic_blend(s: float) -> tuple[float, float, float]:
    """Smooth step b(s) = 10s³ − 15s⁴ + 6s⁵ on [0, 1] and its first two derivatives."""
    if s >= 1.0:
        return 1.0, 0.0, 0.0
    s = max(s, 0.0)
    return (s ** 3 * (10 - 15 * s + 6 * s * s), 30 * s * s * (1 - s) ** 2, 60 * s * (1 - s) * (1 - 2 * s))


@dataclass
class ResumableStream:
    stream: ReferenceStream
    dt: float
    resume_blend_s: float = 0.5
    offset: int = 0                        # steps the stream's time is behind the plant's
    stopped_at: int | None = None          # plant step of the stop, while stopped
    hold_q: np.ndarray | None = None
    blend_k0: int | None = None
    blend_delta: np.ndarray | None = None
    last: ReferenceSample | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if self.resume_blend_s < 0:
            raise ValueError(f"resume_blend_s must be >= 0, got {self.resume_blend_s}")

    def __getattr__(self, name: str):
        return getattr(self.stream, name)   # plan_id, guard, set_plan, needs_pstil ...

    @property
    def stopped(self) -> bool:
        return self.stopped_at is not None

    def stop(self, k: int) -> None:
        """From plant step `k` on, hold the last reference."""
        if self.stopped_at is None:
            self.stopped_at = k
            self.hold_q = None if self.last is None else self.last.q.copy()

    def resume(self, k: int) -> None:
        """From plant step `k` on, go on from where the stream stopped; the
        first sample with a measured position starts the blend from it."""
        if self.stopped_at is None:
            return
        self.offset += max(0, k - self.stopped_at)
        self.stopped_at = None
        self.blend_k0, self.blend_delta = k, None

    def sample(self, k: int, q_actual: np.ndarray | None = None, pstil=None) -> ReferenceSample:
        if self.stopped_at is not None and k >= self.stopped_at:
            q = self.hold_q if self.hold_q is not None else (q_actual if q_actual is not None else None)
            if q is None:
                r = self.stream.sample(k - self.offset, q_actual, pstil)
                q = r.q
            z = np.zeros_like(q)
            return ReferenceSample(k, q.copy(), z, z.copy(), Method.HOLD, False)
        r = self.stream.sample(k - self.offset, q_actual, pstil)
        r.step = k
        if self.blend_k0 is not None and k >= self.blend_k0:
            if self.blend_delta is None:
                self.blend_delta = (q_actual - r.q) if q_actual is not None else np.zeros_like(r.q)
            t_blend = max(self.resume_blend_s, self.dt)
            b, db, ddb = quintic_blend((k - self.blend_k0) * self.dt / t_blend)
            d = self.blend_delta
            r.q = r.q + (1.0 - b) * d
            r.qd = r.qd - (db / t_blend) * d
            r.qdd = r.qdd - (ddb / t_blend ** 2) * d
            if b >= 1.0:
                self.blend_k0 = self.blend_delta = None
        self.last = r
        return r
