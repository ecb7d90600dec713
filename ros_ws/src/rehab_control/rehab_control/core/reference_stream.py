"""Reference streams: what the interpolator publishes, step by step, without ROS.

A stream gives the guarded reference of plant step k. The interpolator node
and the in-process runner call the same stream in the same order (k = 0, 1,
2, ...), so both produce the same references; the guard (joint limits and
the step ceiling of pehlivan2013 eq. 11) is part of the stream because it
keeps state (the last sample).

Sources: ``circle`` (the zhang2011 foot circle, analytic) and ``plan`` (an
exercise plan through via points with LSPB, linear, pulse linear, cubic,
quintic or pan2013's dynamic strategy; ``core/interpolation``).
"""
from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from rehab_contracts.codes import Method
from rehab_contracts.params import CheckedSettings, Param, merged_params, setting, settings_from
from rehab_control.core.circle_trajectory import FootCircle
from rehab_control.core.interpolation.plan import PlanParameters
from rehab_control.core.interpolation.plan_stream import PlanSettings, PlanSource
from rehab_control.core.reference_guard import GuardSettings, ReferenceGuard
from rehab_control.core.reference_sample import ReferenceSample
from rehab_control.core.sine_trajectory import JointSine


class ReferenceStream(Protocol):
    plan_id: str

    def sample(self, k: int, q_actual: np.ndarray | None = None, pstil=None) -> ReferenceSample:
        """The reference of step k; `q_actual` is the latest measured position
        (the pulse-linear method of pan2013 uses it), `pstil` the PSTIL of
        step k-1 (the dynamic strategy uses it; see plan_stream)."""


@dataclass(frozen=True)
class SourceSettings(CheckedSettings):
    """Which reference the interpolator streams."""

    source: str = setting("circle", "reference source: circle (zhang2011), plan (via points) or sine "
                          "(pehlivan2013)", choices=("circle", "plan", "sine"))
    end_frame: str = setting("foot", "URDF frame that follows the circle")


@dataclass(frozen=True)
class StreamSettings:
    """Everything a stream is built from, one settings dataclass per part
    (their fields are the interpolator's parameters: :data:`STREAM_PARAMETERS`)."""

    source: SourceSettings = field(default_factory=SourceSettings)
    guard: GuardSettings = field(default_factory=GuardSettings)
    circle: FootCircle = field(default_factory=FootCircle)
    sine: JointSine = field(default_factory=JointSine)
    plan: PlanSettings = field(default_factory=PlanSettings)
    parameter_plan: PlanParameters = field(default_factory=PlanParameters)

    @classmethod
    def from_values(cls, values: Mapping[str, Any]) -> StreamSettings:
        """From parameter values by name (missing ones keep their defaults)."""
        return cls(**{f.name: settings_from(f.default_factory, values)  # type: ignore[misc]
                      for f in dataclasses.fields(cls)})


#: the interpolator's parameters that shape its stream
STREAM_PARAMETERS: list[Param] = merged_params([f.default_factory for f in dataclasses.fields(StreamSettings)])


@dataclass
class CircleStream:
    """The zhang2011 foot circle through inverse kinematics (analytic)."""

    circle: FootCircle
    guard: ReferenceGuard
    dt: float
    plan_id: str = "zhang2011_circle"

    needs_pstil = False

    def sample(self, k: int, q_actual: np.ndarray | None = None, pstil=None) -> ReferenceSample:
        q, qd, qdd, clamped = self.guard.apply_floats(*self.circle.sample_floats(k * self.dt))
        return ReferenceSample(k, np.array(q), np.array(qd), np.array(qdd), Method.ANALYTIC, clamped)


@dataclass
class SineStream:
    """A sinusoid on one joint (pehlivan2013's wrist flexion/extension); every
    other joint holds the start pose, the first measured position it is given."""

    sine: JointSine
    guard: ReferenceGuard
    dt: float
    plan_id: str = "sine"

    def sample(self, k: int, q_actual: np.ndarray | None = None, pstil=None) -> ReferenceSample:
        if not self.sine.hold and q_actual is not None:
            self.sine = dataclasses.replace(self.sine, hold=tuple(float(x) for x in q_actual))
        q, qd, qdd = self.sine.sample(k * self.dt)
        q, qd, qdd, clamped = self.guard.apply(q, qd, qdd)
        return ReferenceSample(k, q, qd, qdd, Method.ANALYTIC, clamped)


def build_stream(model, values: Mapping[str, Any], dt: float) -> ReferenceStream:
    """The interpolator's stream from its parameter values by name (raises ValueError)."""
    return make_stream(model, StreamSettings.from_values(values), dt)


def make_stream(model, settings: StreamSettings, dt: float) -> ReferenceStream:
    """The stream of `settings` for `model` at period `dt` (raises ValueError)."""
    guard = settings.guard.guard(model, dt)
    source = settings.source.source
    if source == "plan":
        plan_source = PlanSource(guard, dt, settings.plan, n=model.nq)
        plan = settings.parameter_plan.make(model.joint_names, settings.plan.max_plan_duration_s)
        if plan is not None:
            plan_source.set_plan(plan, 0)
        return plan_source
    if source == "sine":
        sine = dataclasses.replace(settings.sine, n_joints=model.nq)
        j = sine.joint
        for t in np.linspace(0.0, 1.0 / sine.frequency_hz, 64):  # a sine outside the range is refused
            q = sine.sample(float(t))[0][j]
            if not guard.lower[j] - 1e-12 <= q <= guard.upper[j] + 1e-12:
                raise ValueError(f"the sine leaves the joint range: {q:.4g} rad on joint {j} outside "
                                 f"[{guard.lower[j]:.4g}, {guard.upper[j]:.4g}]")
        return SineStream(sine, guard, dt)
    lengths = model.link_lengths(settings.source.end_frame)
    if model.nq != 2 or len(lengths) < 2:
        raise ValueError(f"the circle source needs a planar 2-link robot, this one has {model.nq} joints")
    circle = dataclasses.replace(settings.circle, a1=lengths[0], a2=lengths[1])
    circle.sample(0.0)  # raises if the circle is out of reach
    return CircleStream(circle, guard, dt)
