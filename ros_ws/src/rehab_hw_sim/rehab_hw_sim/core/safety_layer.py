"""The plant's hardware safety layer (README "Time" and "Safety"; akdogan2011 "Safety").

Between the controller's command and the motors, whatever the controller
does:

* torque saturation at the actuator limits (the URDF's effort limits, or the
  actuator tables of the paper);
* limit switches: a joint past its hardware range engages the brakes;
* an overspeed limit: a joint faster than its velocity limit enters safe hold;
* a command watchdog: no valid command for ``watchdog_s`` enters safe hold;
* a latched emergency stop: brakes engaged, motor torque off, until reset.

Safe hold is the plant's own hold controller, derived from the robot's
model (:mod:`rehab_hw_sim.core.safe_hold`): gravity compensation on the
nominal model plus a critically damped stop and hold whose gains follow the
joint's inertia at the pose where the hold began, the period and the joint's
own effort and velocity limits, so a light robot is held as calmly as a
heavy leg, and a leg is never dropped. Entering it while the limb moves, the
torque blends from what the motors applied to the hold's over
``hold_ramp_s`` (no torque step). Every clipped hold torque is counted with
the commands' (``saturations``; ``hold_saturations`` alone). A hold that
itself oversteps a limit (a joint faster than its limit and than when the
hold began, or a hold torque clipped for ``hold_saturation_s``) escalates
to a category-0 stop: the emergency stop, torque off, brakes on. Safe hold
and emergency stop are latched: only an explicit reset (the therapist's
side) clears them.

After a reset the torque re-enters bumplessly: it moves from the torque
that carried the limb where it stopped to the commander's over
``reset_ramp_s``. After a safe hold that is the hold torque (what the motors
were applying); after an emergency stop (motors off, brakes on) it is the
torque the motors applied just before the brakes caught the limb, with the
hold's PD to where they caught it — the nominal model's gravity alone would
re-enter with up to 1/0.8 of the real limb's weight plus what the patient
carries (zhang2011's plant is 20 % off the model). Only when that torque was
itself suspect (saturated, or the stop was a limit switch) does the
re-entry start from the nominal hold torque. The ramp advances only while
every joint is slower than ``reset_speed_share`` of its limit, and goes back
while one is faster, so the commander's torque takes over no faster than
the limb stays well inside its speed limit.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from rehab_contracts.codes import SafetyState  # noqa: E402  (re-exported: the plant's states)
from rehab_hw_sim.core import safe_hold
from rehab_hw_sim.core.safe_hold import HoldGains

#: after a reset, the command's share falls this many times faster than it grows while the limb is too fast
RAMP_BACK_RATE = 1.0


@dataclass
class SafetyLimits:
    effort: np.ndarray          # |tau| <= effort [N m]
    lower: np.ndarray           # limit switches [rad]
    upper: np.ndarray
    velocity: np.ndarray        # |qdot| <= velocity [rad/s]
    watchdog_s: float = 0.05    # no valid command for this long -> safe hold
    hold_kp: float = 1e5        # safe-hold stiffness ceiling [N m/rad] (the model's derivation decides below it)
    hold_kd: float = 1e4        # safe-hold damping ceiling [N m s/rad]
    reset_ramp_s: float = 0.5   # after a reset: hold torque -> command over this long (bumpless)
    period_s: float = 0.001     # the control period the layer is applied at [s]
    hold_ramp_s: float = 0.05   # entering the hold: applied torque -> hold torque over this long [s]
    hold_saturation_s: float = 0.1       # a hold torque clipped this long -> category-0 stop [s]
    hold_overspeed_share: float = 0.1    # a joint this much faster than its limit (and than at the hold's
    #                                      start) during the hold -> category-0 stop
    reset_speed_share: float = 0.6       # the reset ramp advances only below this share of every speed limit

    def __post_init__(self) -> None:
        for name in ("effort", "lower", "upper", "velocity"):
            setattr(self, name, np.asarray(getattr(self, name), dtype=float))
        if np.any(self.effort <= 0) or np.any(self.velocity <= 0):
            raise ValueError("effort and velocity limits must be positive")
        if np.any(self.lower >= self.upper):
            raise ValueError("every lower joint limit must be below its upper limit")
        if self.watchdog_s <= 0:
            raise ValueError("watchdog_s must be positive")
        if self.hold_kp <= 0 or self.hold_kd < 0:
            raise ValueError("hold gains must be positive")
        if self.period_s <= 0 or self.hold_ramp_s < 0 or self.hold_saturation_s <= 0:
            raise ValueError("period_s and hold_saturation_s must be positive, hold_ramp_s not negative")
        if self.hold_overspeed_share < 0 or not 0 < self.reset_speed_share <= 1:
            raise ValueError("hold_overspeed_share must be >= 0 and reset_speed_share in (0, 1]")


@dataclass
class SafetyLayer:
    limits: SafetyLimits
    gravity: Callable[[np.ndarray], np.ndarray]   # nominal-model gravity torque
    #: nominal-model joint-space inertia M(q) (RobotModel.mass_matrix); None: the fixed ceilings hold_kp/hold_kd
    mass_matrix: Callable[[np.ndarray], np.ndarray] | None = None
    state: SafetyState = SafetyState.OK
    reason: str = ""
    hold_position: np.ndarray | None = None       # the hold's target (the damped stop's rest point)
    last_valid_t: float = 0.0
    saturations: int = 0                          # steps with a clipped torque, commanded or the hold's
    hold_saturations: int = 0                     # of them, steps with a clipped hold torque
    escalations: int = 0                          # safe holds that escalated to a category-0 stop
    saturated_joints: list[int] = field(default_factory=list)
    events: list[tuple[float, str]] = field(default_factory=list)
    ramp_from: np.ndarray | None = None   # after a reset: the hold position the torque ramps away from
    ramp_t0: float = 0.0
    ramp_share: float = 0.0               # after a reset: the command's share of the torque (0 -> 1)
    ramp_feedforward: np.ndarray | None = None   # after an e-stop's reset: the torque the ramp starts from
    last_applied: np.ndarray | None = None       # the motors' torque of the last step without brakes (unsaturated)
    stop_torque: np.ndarray | None = None        # while e-stopped: last_applied when the brakes engaged
    hold_gains: HoldGains | None = None          # the hold's gains (derived at the pose where it began)
    hold_t0: float = 0.0
    hold_from: np.ndarray | None = None          # entering the hold: the torque it blends from
    hold_entry_speed: np.ndarray | None = None   # |qdot| when the hold began
    hold_clipped_since: float | None = None      # the hold torque has been clipped since then
    _motor: np.ndarray | None = None             # the torque of the last step without brakes (even saturated)
    _last_v: np.ndarray | None = None            # the velocity of the last step

    @property
    def counters(self) -> dict[str, int]:
        """What the layer counted (the plant's /rehab/safety and its analysis)."""
        return {"saturations": self.saturations, "hold_saturations": self.hold_saturations,
                "escalations": self.escalations}

    # ------------------------------------------------------------------
    def emergency_stop(self, t: float, reason: str, *, keep_torque: bool = True) -> None:
        """Brakes on, torque off, latched. `keep_torque`: the torque applied
        until now may carry the limb again on reset (False: a limit switch)."""
        if self.state != SafetyState.ESTOP:
            self.stop_torque = None if self.last_applied is None or not keep_torque else self.last_applied.copy()
            self.state = SafetyState.ESTOP
            self.reason = reason
            self.hold_gains = self.hold_from = self._motor = None
            self.events.append((t, f"emergency stop: {reason}"))

    def enter_safe_hold(self, t: float, q: np.ndarray, reason: str, v: np.ndarray | None = None) -> None:
        """Latch the safe hold: the damped stop from (q, `v`) (None: the last
        velocity the layer saw), blended in from the motors' torque."""
        if self.state == SafetyState.OK:
            q = np.array(q, dtype=float)
            v = np.array(self._last_v if v is None and self._last_v is not None else
                         (np.zeros_like(q) if v is None else v), dtype=float)
            self.state = SafetyState.SAFE_HOLD
            self.reason = reason
            self.hold_gains = self._gains(q, v)
            self.hold_position = safe_hold.stop_target(q, v, self.hold_gains, self.limits.lower, self.limits.upper)
            self.hold_t0 = t
            # an overspeed's torque is what drove the joint too fast: not one to blend from
            self.hold_from = None if self._motor is None or reason.startswith("overspeed") else self._motor.copy()
            self.hold_entry_speed = np.abs(v)
            self.hold_clipped_since = None
            self.ramp_from = self.ramp_feedforward = None
            self.events.append((t, f"safe hold: {reason}"))

    def reset(self, t: float, q: np.ndarray | None = None) -> str:
        """Clear a latched stop. Returns what was cleared.

        With `q` (the joints now), the torque re-enters bumplessly: for
        ``reset_ramp_s`` it blends from the hold torque at the stop's position
        (the brakes' position after an emergency stop) to the command, so a
        stop of any length resumes without a torque step."""
        was = self.state
        if was != SafetyState.OK and q is not None and self.limits.reset_ramp_s > 0:
            self.ramp_from = np.array(self.hold_position if self.hold_position is not None else q, dtype=float)
            self.ramp_t0 = t
            self.ramp_share = 0.0
            self.ramp_feedforward = self.stop_torque if was == SafetyState.ESTOP else None
            if self.hold_gains is None:
                self.hold_gains = self._gains(self.ramp_from)
        self.stop_torque = None
        self.state = SafetyState.OK
        self.reason = ""
        self.hold_position = None
        self.hold_from = None
        self.last_valid_t = t
        self.events.append((t, f"reset from {was.name}"))
        return was.name

    # ------------------------------------------------------------------
    def _gains(self, q: np.ndarray, v: np.ndarray | None = None) -> HoldGains:
        """The hold's gains at pose `q` and velocity `v` (safe_hold.hold_gains),
        or the fixed ceilings when the layer has no inertia model."""
        lim = self.limits
        if self.mass_matrix is None:
            n = len(lim.effort)
            m = np.full(n, lim.hold_kd ** 2 / (4.0 * lim.hold_kp)) if lim.hold_kd > 0 else np.ones(n)
            return HoldGains(m, np.sqrt(lim.hold_kp / m))
        speed = np.zeros_like(lim.velocity) if v is None else np.abs(v)
        return safe_hold.hold_gains(self.mass_matrix(q), self.gravity(q), lim.effort, lim.velocity, speed,
                                    lim.period_s, lim.hold_kp, lim.hold_kd)

    def hold_torque(self, q: np.ndarray, v: np.ndarray, target: np.ndarray,
                    gains: HoldGains | None = None) -> np.ndarray:
        """Gravity compensation on the nominal model + the model-derived hold
        to `target` (gains at `q` unless given), clipped to the effort limits."""
        gains = gains if gains is not None else self._gains(q)
        tau = safe_hold.hold_torque(self.gravity(q), gains, target, q, v)
        return np.clip(tau, -self.limits.effort, self.limits.effort)

    def reentry_torque(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Where the torque starts after a reset: the hold torque, or after an
        emergency stop the torque that carried the limb when the brakes
        engaged, with the hold's PD to the position they held."""
        assert self.ramp_from is not None
        gains = self.hold_gains if self.hold_gains is not None else self._gains(self.ramp_from)
        if self.ramp_feedforward is None:
            return self.hold_torque(q, v, self.ramp_from, gains)
        w = gains.omega
        tau = self.ramp_feedforward + gains.inertia * (w * w * (self.ramp_from - q) - 2.0 * w * v)
        return np.clip(tau, -self.limits.effort, self.limits.effort)

    def apply(self, t: float, q: np.ndarray, v: np.ndarray, command: np.ndarray | None,
              fresh: bool | None = None) -> tuple[np.ndarray, bool]:
        """Torque to send to the motors this step and whether the brakes are on.

        `command` is the controller's valid command for this step, or None when
        it was missing or rejected (then the motors keep their last torque
        this step; the watchdog's hold follows).
        `fresh` (default: command is not None) feeds the watchdog: a command
        held over from an earlier period after a deadline miss is not fresh.
        """
        if fresh is None:
            fresh = command is not None
        lim = self.limits
        self.saturated_joints = []
        self._last_v = v
        # Limit switches and overspeed are checked on the true state (in
        # Python floats: for a few joints, numpy's per-call cost is the cost).
        qs, vs = np.asarray(q, dtype=float).tolist(), np.asarray(v, dtype=float).tolist()
        joints = range(len(qs))
        lo, hi, top = lim.lower.tolist(), lim.upper.tolist(), lim.velocity.tolist()
        out, fast = [], []
        for i in joints:
            if qs[i] < lo[i] or qs[i] > hi[i]:
                out.append(i)
            if abs(vs[i]) > top[i]:
                fast.append(i)
        if out and self.state != SafetyState.ESTOP:
            self.emergency_stop(t, "limit switch on joint(s) " + ", ".join(str(i) for i in out), keep_torque=False)
        if fast and self.state == SafetyState.SAFE_HOLD:
            self._check_hold_speed(t, v, fast)
        if fast and self.state == SafetyState.OK:
            self.enter_safe_hold(t, q, "overspeed on joint(s) " + ", ".join(str(i) for i in fast), v)
        if fresh:
            self.last_valid_t = t
        elif self.state == SafetyState.OK and t - self.last_valid_t > lim.watchdog_s + 1e-12:
            self.enter_safe_hold(t, q, f"watchdog: no valid command for {t - self.last_valid_t:.3f} s", v)

        if self.state == SafetyState.ESTOP:
            return np.zeros_like(q), True
        if self.state == SafetyState.SAFE_HOLD:
            return self._safe_hold(t, q, v)
        if command is None:
            # A missing or rejected command: the motors keep their last torque
            # (as a realtime deadline miss holds the last command) until the
            # watchdog's hold blends in; before any, hold where we are.
            if self._motor is not None:
                return self._applied(self._motor, saturated=self.last_applied is None), False
            tau = safe_hold.hold_torque(self.gravity(q), self._gains(q, v), q, q, v)
            return self._applied(self._clip_hold(t, tau, escalate=False)), False
        if self.ramp_from is not None:
            # after a reset: from the hold torque at the stop's position to the
            # command (bumpless), no faster than the limb stays slow
            slow = all(abs(vs[i]) <= lim.reset_speed_share * top[i] for i in joints)
            step = lim.period_s / lim.reset_ramp_s
            self.ramp_share = (min(1.0, self.ramp_share + step) if slow else
                               max(0.0, self.ramp_share - RAMP_BACK_RATE * step))
            if self.ramp_share >= 1.0:
                self.ramp_from = self.ramp_feedforward = None
            else:
                a = self.ramp_share
                command = (1.0 - a) * self.reentry_torque(q, v) + a * np.asarray(command)
        # saturation: np.clip(command, -effort, effort) joint by joint (a NaN stays NaN, as there)
        command = np.asarray(command, dtype=float).tolist()
        effort = lim.effort.tolist()
        clipped, sat = [], []
        for i in joints:
            c, e = command[i], effort[i]
            if c < -e or c > e:          # (a NaN is neither: it passes, as through np.clip)
                c = -e if c < -e else e
            if c != command[i]:
                sat.append(i)
            clipped.append(c)
        if sat:
            self.saturations += 1
            self.saturated_joints = sat
        return self._applied(np.array(clipped), saturated=bool(sat)), False

    # ------------------------------------------------------------------ the hold
    def _safe_hold(self, t: float, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, bool]:
        """The hold's torque this step: blended in from the motors' torque,
        clipped and counted; escalated when it cannot hold within the limits."""
        lim = self.limits
        assert self.hold_position is not None
        if self.hold_gains is None:
            self.hold_gains = self._gains(q, v)
        tau = safe_hold.hold_torque(self.gravity(q), self.hold_gains, self.hold_position, q, v)
        if self.hold_from is not None:
            a = (t - self.hold_t0) / lim.hold_ramp_s if lim.hold_ramp_s > 0 else 1.0
            if a >= 1.0:
                self.hold_from = None
            else:
                tau = (1.0 - a) * self.hold_from + a * tau
        tau = self._clip_hold(t, tau, escalate=True)
        if self.state == SafetyState.ESTOP:
            return np.zeros_like(q), True
        return self._applied(tau), False

    def _clip_hold(self, t: float, tau: np.ndarray, *, escalate: bool) -> np.ndarray:
        """Clip a hold torque to the effort limits, counted; a hold clipped for
        ``hold_saturation_s`` escalates to a category-0 stop."""
        effort = self.limits.effort
        over = np.flatnonzero(np.abs(tau) > effort)
        if over.size == 0:
            self.hold_clipped_since = None
            return tau
        self.saturations += 1
        self.hold_saturations += 1
        self.saturated_joints = over.tolist()
        if escalate:
            if self.hold_clipped_since is None:
                self.hold_clipped_since = t
            elif t - self.hold_clipped_since >= self.limits.hold_saturation_s - 1e-12:
                self._escalate(t, f"the safe hold needs more than the effort limit of joint(s) "
                                  f"{', '.join(str(i) for i in over)} for {t - self.hold_clipped_since:.3f} s")
        return np.clip(tau, -effort, effort)

    def _check_hold_speed(self, t: float, v: np.ndarray, fast: list[int]) -> None:
        """During the hold, a joint faster than its limit and than when the
        hold began (by ``hold_overspeed_share`` of the limit): the hold does
        not slow it, so the brakes must."""
        lim = self.limits
        entry = self.hold_entry_speed if self.hold_entry_speed is not None else np.zeros_like(lim.velocity)
        worse = [i for i in fast
                 if abs(float(v[i])) > max(lim.velocity[i], entry[i]) + lim.hold_overspeed_share * lim.velocity[i]]
        if worse:
            what = ", ".join(f"{i} ({abs(float(v[i])):.3g} rad/s, limit {lim.velocity[i]:.3g})" for i in worse)
            self._escalate(t, f"overspeed during the safe hold on joint(s) {what}")

    def _escalate(self, t: float, why: str) -> None:
        self.escalations += 1
        self.emergency_stop(t, f"category-0 stop (torque off, brakes on): {why}; the hold was for: {self.reason}",
                            keep_torque=False)

    def _applied(self, tau: np.ndarray, saturated: bool = False) -> np.ndarray:
        """Remember the motors' torque (for an e-stop's re-entry); a saturated
        torque is not one to re-enter with."""
        self._motor = tau
        self.last_applied = None if saturated else tau
        return tau
