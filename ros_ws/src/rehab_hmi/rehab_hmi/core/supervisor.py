"""The HMI's safety supervisor, on top of the plant's hardware layer
(akdogan2011 section 3.1.2.4: "a dual layer of safety": limit switches and an
emergency button in hardware; torque, angle and current limits in software).

Per step it checks the exercise's limits (rules ``safety.limits`` per
movement: force at the movement's sensor, speed, angle beyond the
therapist's ROM by more than a margin) and the plant's state, and turns an
event into a stop of the category the rules give it (``safety.events``,
IEC 60204-1):

- category 0: brakes on and motor torque off at once (the plant's
  emergency stop) — emergency button, plant fault;
- category 1: controlled stop (the reference decelerates to rest within
  ``stop_ramp_s`` under position control), then brakes and torque off —
  angle or speed limit, sensor fault;
- category 2: controlled stop, then held under position control — force
  limit; a force limit also re-initialises: the limb is brought back to the
  exercise's start (akdogan2011 section 5.6: "the RM stops and the position
  is initialized when the limits of force values are reached").

Every stop is latched: only the therapist's side (the CLI, the HMI's own
reset service with a therapist requester) may reset it. A session may not
start before the force sensors are tared.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

THERAPIST_REQUESTERS = ("therapist", "cli", "hmi")


@dataclass
class Stop:
    t_s: float
    category: int
    event: str
    reason: str

    def as_dict(self) -> dict:
        return {"t_s": self.t_s, "category": self.category, "event": self.event, "reason": self.reason}


@dataclass
class Limits:
    """The exercise's limits. ``approach_from`` is where the limb stood when
    the exercise started, while the robot is still bringing it into the ROM:
    the angle band then reaches back to that angle (the approach moves the
    limb toward the ROM, never further out) and narrows to the ROM once the
    limb is inside it."""
    force_n: float
    speed_rad_s: float
    rom: tuple[float, float]       # the therapist's ROM (any order) [rad]
    rom_margin_rad: float
    approach_from: float | None = None

    @property
    def rom_band(self) -> tuple[float, float]:
        lo, hi = sorted(self.rom)
        return lo - self.rom_margin_rad, hi + self.rom_margin_rad

    @property
    def angle_band(self) -> tuple[float, float]:
        lo, hi = self.rom_band
        if self.approach_from is None:
            return lo, hi
        return min(lo, self.approach_from - self.rom_margin_rad), max(hi, self.approach_from + self.rom_margin_rad)


@dataclass
class Supervisor:
    limits: Limits
    categories: dict[str, int]
    tared: bool = False
    stop: Stop | None = None
    history: list[Stop] = field(default_factory=list)

    @property
    def stopped(self) -> bool:
        return self.stop is not None

    def may_start(self) -> str | None:
        if not self.tared:
            return "the force sensors are not tared: tare them before the session"
        if self.stop is not None:
            return f"a stop is latched ({self.stop.event}: {self.stop.reason}); the therapist must reset it"
        return None

    def trigger(self, t: float, event: str, reason: str, force: bool = False, category: int | None = None) \
            -> Stop | None:
        """Latch a stop (the first one wins until a reset; `force` lets a
        category-0 event take over a running controlled stop). The category is
        the rules' for the event, or `category` for the therapist's own stops."""
        cat = int(self.categories.get(event, 0)) if category is None else int(category)
        if self.stop is not None and not (force and cat < self.stop.category):
            return None
        s = Stop(float(t), cat, event, reason)
        self.stop = s
        self.history.append(s)
        return s

    def start_from(self, q: float) -> None:
        """The exercise starts with the limb at `q`: outside the ROM band the
        angle limit allows the approach from there (see `Limits`)."""
        lo, hi = self.limits.rom_band
        self.limits.approach_from = None if lo <= q <= hi else float(q)

    def check(self, t: float, q: float, v: float, force_n: float, taught_force_limit_n: float | None = None,
              plant_fault: str | None = None) -> Stop | None:
        """Check one step of the exercise joint (angle q, speed v, force at the sensor)."""
        if plant_fault:
            return self.trigger(t, "plant_fault", plant_fault, force=True)
        if self.stop is not None:
            return None
        lim = self.limits
        if not (math.isfinite(q) and math.isfinite(v) and math.isfinite(force_n)):
            return self.trigger(t, "sensor_fault", "a non-finite joint or force reading")
        if lim.approach_from is not None and lim.rom_band[0] <= q <= lim.rom_band[1]:
            lim.approach_from = None           # in the ROM: the approach is over, the band narrows
        lo, hi = lim.angle_band
        if not lo <= q <= hi:
            r_lo, r_hi = sorted(lim.rom)
            via = "" if lim.approach_from is None else \
                f" and the approach from {math.degrees(lim.approach_from):.1f} deg"
            return self.trigger(t, "angle_limit", f"angle {math.degrees(q):.1f} deg outside the ROM "
                                f"{math.degrees(r_lo):.1f}..{math.degrees(r_hi):.1f} deg{via}"
                                f" by more than {math.degrees(lim.rom_margin_rad):.1f} deg")
        if abs(v) > lim.speed_rad_s:
            return self.trigger(t, "speed_limit", f"speed {math.degrees(abs(v)):.1f} deg/s above the limit "
                                f"{math.degrees(lim.speed_rad_s):.1f} deg/s")
        if abs(force_n) > lim.force_n:
            return self.trigger(t, "force_limit", f"force {abs(force_n):.1f} N above the limit {lim.force_n:.1f} N")
        if taught_force_limit_n is not None and abs(force_n) > taught_force_limit_n:
            return self.trigger(t, "taught_force_limit", f"force {abs(force_n):.1f} N above the taught limit "
                                f"{taught_force_limit_n:.1f} N")
        return None

    def emergency_button(self, t: float, requester: str, reason: str) -> Stop | None:
        return self.trigger(t, "emergency_button", f"{requester or 'unknown'}: {reason or 'emergency stop'}",
                            force=True)

    def reset(self, requester: str) -> tuple[bool, str]:
        """Only the therapist's side resets (requester 'therapist[:id]', 'cli[...]' or 'hmi[...]')."""
        who = (requester or "").strip().lower()
        if not any(who == r or who.startswith(r + ":") or who.startswith(r + "/") for r in THERAPIST_REQUESTERS):
            return False, (f"reset refused: only the therapist's side (CLI or HMI) may reset a stop, not "
                           f"{requester or 'an anonymous requester'!r}")
        if self.stop is None:
            return True, "nothing to reset"
        was = self.stop
        self.stop = None
        return True, f"cleared category {was.category} stop ({was.event}: {was.reason})"


def controlled_stop_reference(q0: float, v0: float, ramp_s: float, t: float) -> tuple[float, float, float]:
    """The reference of a controlled stop: the velocity ramps from v0 to 0 in
    `ramp_s`, the position follows; (q, q̇, q̈) at time t after the stop."""
    if ramp_s <= 0 or t >= ramp_s:
        tt = max(0.0, ramp_s)
        return q0 + v0 * tt / 2, 0.0, 0.0
    a = -v0 / ramp_s
    return q0 + v0 * t + 0.5 * a * t * t, v0 + a * t, a


def joint_force(tau_ext: np.ndarray, j: int, radius_m: float) -> float:
    """The exercise joint's interaction torque as a force at the sensor radius [N]."""
    return float(tau_ext[j]) / radius_m
