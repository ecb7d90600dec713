"""The plant's hardware safety layer (README "Time" and "Safety"; akdogan2011 "Safety").

Between the controller's command and the motors, whatever the controller
does:

* torque saturation at the actuator limits (the URDF's effort limits, or the
  actuator tables of the paper);
* limit switches: a joint past its hardware range engages the brakes;
* an overspeed limit: a joint faster than its velocity limit enters safe hold;
* a command watchdog: no valid command for ``watchdog_s`` enters safe hold;
* a latched emergency stop: brakes engaged, motor torque off, until reset.

Safe hold is the plant's own hold controller: gravity compensation on the
nominal model plus a stiff PD to the position at the moment of the fault, so
a leg is never dropped. Safe hold and emergency stop are latched: only an
explicit reset (the therapist's side) clears them.

After a reset the torque re-enters bumplessly: it moves from the torque
that carried the limb where it stopped to the commander's over
``reset_ramp_s``. After a safe hold that is the hold torque (what the motors
were applying); after an emergency stop (motors off, brakes on) it is the
torque the motors applied just before the brakes caught the limb, with the
stiff PD to where they caught it — the nominal model's gravity alone would
re-enter with up to 1/0.8 of the real limb's weight plus what the patient
carries (zhang2011's plant is 20 % off the model). Only when that torque was
itself suspect (saturated, or the stop was a limit switch) does the
re-entry start from the nominal hold torque.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from rehab_contracts.codes import SafetyState  # noqa: E402  (re-exported: the plant's states)


@dataclass
class SafetyLimits:
    effort: np.ndarray          # |tau| <= effort [N m]
    lower: np.ndarray           # limit switches [rad]
    upper: np.ndarray
    velocity: np.ndarray        # |qdot| <= velocity [rad/s]
    watchdog_s: float = 0.05    # no valid command for this long -> safe hold
    hold_kp: float = 2000.0     # safe-hold stiffness [N m/rad]
    hold_kd: float = 100.0      # safe-hold damping [N m s/rad]
    reset_ramp_s: float = 0.5   # after a reset: hold torque -> command over this long (bumpless)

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


@dataclass
class SafetyLayer:
    limits: SafetyLimits
    gravity: Callable[[np.ndarray], np.ndarray]   # nominal-model gravity torque
    state: SafetyState = SafetyState.OK
    reason: str = ""
    hold_position: np.ndarray | None = None
    last_valid_t: float = 0.0
    saturations: int = 0
    saturated_joints: list[int] = field(default_factory=list)
    events: list[tuple[float, str]] = field(default_factory=list)
    ramp_from: np.ndarray | None = None   # after a reset: the hold position the torque ramps away from
    ramp_t0: float = 0.0
    ramp_feedforward: np.ndarray | None = None   # after an e-stop's reset: the torque the ramp starts from
    last_applied: np.ndarray | None = None       # the motors' torque of the last step without brakes (unsaturated)
    stop_torque: np.ndarray | None = None        # while e-stopped: last_applied when the brakes engaged

    # ------------------------------------------------------------------
    def emergency_stop(self, t: float, reason: str, *, keep_torque: bool = True) -> None:
        """Brakes on, torque off, latched. `keep_torque`: the torque applied
        until now may carry the limb again on reset (False: a limit switch)."""
        if self.state != SafetyState.ESTOP:
            self.stop_torque = None if self.last_applied is None or not keep_torque else self.last_applied.copy()
            self.state = SafetyState.ESTOP
            self.reason = reason
            self.events.append((t, f"emergency stop: {reason}"))

    def enter_safe_hold(self, t: float, q: np.ndarray, reason: str) -> None:
        if self.state == SafetyState.OK:
            self.state = SafetyState.SAFE_HOLD
            self.reason = reason
            self.hold_position = np.array(q, dtype=float)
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
            self.ramp_feedforward = self.stop_torque if was == SafetyState.ESTOP else None
        self.stop_torque = None
        self.state = SafetyState.OK
        self.reason = ""
        self.hold_position = None
        self.last_valid_t = t
        self.events.append((t, f"reset from {was.name}"))
        return was.name

    # ------------------------------------------------------------------
    def hold_torque(self, q: np.ndarray, v: np.ndarray, target: np.ndarray) -> np.ndarray:
        """Gravity compensation on the nominal model + stiff PD to `target`."""
        lim = self.limits
        tau = self.gravity(q) + lim.hold_kp * (target - q) - lim.hold_kd * v
        return np.clip(tau, -lim.effort, lim.effort)

    def reentry_torque(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Where the torque starts after a reset: the hold torque, or after an
        emergency stop the torque that carried the limb when the brakes
        engaged, with the stiff PD to the position they held."""
        assert self.ramp_from is not None
        if self.ramp_feedforward is None:
            return self.hold_torque(q, v, self.ramp_from)
        lim = self.limits
        tau = self.ramp_feedforward + lim.hold_kp * (self.ramp_from - q) - lim.hold_kd * v
        return np.clip(tau, -lim.effort, lim.effort)

    def apply(self, t: float, q: np.ndarray, v: np.ndarray, command: np.ndarray | None,
              fresh: bool | None = None) -> tuple[np.ndarray, bool]:
        """Torque to send to the motors this step and whether the brakes are on.

        `command` is the controller's valid command for this step, or None when
        it was missing or rejected (then the plant holds position this step).
        `fresh` (default: command is not None) feeds the watchdog: a command
        held over from an earlier period after a deadline miss is not fresh.
        """
        if fresh is None:
            fresh = command is not None
        lim = self.limits
        self.saturated_joints = []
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
        if fast and self.state == SafetyState.OK:
            self.enter_safe_hold(t, q, "overspeed on joint(s) " + ", ".join(str(i) for i in fast))
        if fresh:
            self.last_valid_t = t
        elif self.state == SafetyState.OK and t - self.last_valid_t > lim.watchdog_s + 1e-12:
            self.enter_safe_hold(t, q, f"watchdog: no valid command for {t - self.last_valid_t:.3f} s")

        if self.state == SafetyState.ESTOP:
            return np.zeros_like(q), True
        if self.state == SafetyState.SAFE_HOLD:
            assert self.hold_position is not None
            return self._applied(self.hold_torque(q, v, self.hold_position)), False
        if command is None:
            # A single missing or rejected command: hold where we are.
            return self._applied(self.hold_torque(q, v, q)), False
        if self.ramp_from is not None:
            # after a reset: from the hold torque at the stop's position to the command (bumpless)
            a = (t - self.ramp_t0) / lim.reset_ramp_s
            if a >= 1.0:
                self.ramp_from = self.ramp_feedforward = None
            else:
                a = max(a, 0.0)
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

    def _applied(self, tau: np.ndarray, saturated: bool = False) -> np.ndarray:
        """Remember the motors' torque (for an e-stop's re-entry); a saturated
        torque is not one to re-enter with."""
        self.last_applied = None if saturated else tau
        return tau
