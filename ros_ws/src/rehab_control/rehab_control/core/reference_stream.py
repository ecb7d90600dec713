"""Reference streams: what the interpolator publishes, step by step, without ROS.

A stream gives the guarded reference of plant step k. The interpolator node
and the in-process runner call the same stream in the same order (k = 0, 1,
2, ...), so both produce the same references; the guard (joint limits and
the step ceiling of pehlivan2013 eq. 11) is part of the stream because it
keeps state (the last sample).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from rehab_control.core.circle_trajectory import FootCircle
from rehab_control.core.reference_guard import ReferenceGuard


@dataclass
class ReferenceSample:
    step: int
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    method: int          # rehab_msgs/Reference METHOD_* value
    clamped: bool = False


class ReferenceStream(Protocol):
    plan_id: str

    def sample(self, k: int, q_actual: np.ndarray | None = None) -> ReferenceSample:
        """The reference of step k; `q_actual` is the latest measured position
        (the pulse-linear method of pan2013 uses it)."""


METHOD_ANALYTIC = 5


@dataclass
class CircleStream:
    """The zhang2011 foot circle through inverse kinematics (analytic)."""

    circle: FootCircle
    guard: ReferenceGuard
    dt: float
    plan_id: str = "zhang2011_circle"

    def sample(self, k: int, q_actual: np.ndarray | None = None) -> ReferenceSample:
        q, qd, qdd = self.circle.sample(k * self.dt)
        q, qd, qdd, clamped = self.guard.apply(q, qd, qdd)
        return ReferenceSample(k, q, qd, qdd, METHOD_ANALYTIC, clamped)


def make_guard(model, max_velocity, limit_margin_rad: float, dt: float) -> ReferenceGuard:
    """Joint limits (less a margin) and the per-period step ceiling from
    `max_velocity` ([0] = the URDF's velocity limits)."""
    vmax = list(max_velocity)
    vmax = np.asarray(model.velocity_limit if (len(vmax) == 1 and vmax[0] == 0) else vmax, dtype=float)
    return ReferenceGuard(model.lower + limit_margin_rad, model.upper - limit_margin_rad, vmax * dt)


def build_stream(model, p: dict, dt: float) -> ReferenceStream:
    """The interpolator's stream from its parameters (raises ValueError)."""
    if p["source"] != "circle":
        raise ValueError(f"unknown reference source '{p['source']}'")
    lengths = model.link_lengths(p["end_frame"])
    if model.nq != 2 or len(lengths) < 2:
        raise ValueError(f"the circle source needs a planar 2-link robot, this one has {model.nq} joints")
    circle = FootCircle(center_x=p["circle_center_x"], center_y=p["circle_center_y"], radius=p["circle_radius"],
                        period_s=p["circle_period_s"], a1=lengths[0], a2=lengths[1])
    circle.sample(0.0)  # raises if the circle is out of reach
    return CircleStream(circle, make_guard(model, p["max_velocity"], p["limit_margin_rad"], dt), dt)
