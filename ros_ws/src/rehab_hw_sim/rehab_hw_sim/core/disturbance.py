"""Disturbance episodes of the patient (pan2013's small and large disturbances).

pan2013's subject deliberately disturbed the exercise "for a short time"
(§IV.B); the PSTIL it detects comes from "forearm slight quiver, sudden
twitch, abruptly severe tremor, external disturbance" (§II). An episode is
``(kind, start_s, duration_s, size_nm)``; its joint torque [N m] adds to the
patient's other torques on ``joint`` (and so is felt by the force sensor):

- ``twitch``: sudden twitch pulses: half-sine pulses of ``twitch_pulse_s``
  at Poisson times (rate ``twitch_rate_hz``, at least one) inside the
  episode, each of amplitude size·(1 ± jitter) and random sign;
- ``tremor``: a tremor burst: size·(1 ± jitter)·sin(2π f t + φ), f uniform in
  ``tremor_hz`` and φ uniform, under raised-cosine ramps of ``ramp_s``;
- ``push``: a push against the motion: −size·(1 ± jitter)·tanh(q̇ / v0) with
  raised-cosine ramps of ``ramp_s``, q̇ the joint's actual velocity and
  v0 = ``push_velocity_scale`` (so it resists whichever way the limb moves,
  without a sign jump at rest).

Everything random is drawn once, at construction, from
``np.random.default_rng([seed, 0xD15])`` (independent of the sensor noise,
which uses ``seed`` alone): the same seed gives the same disturbance.
``scale`` multiplies every size (a session's "small" vs "large").
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

KINDS = ("twitch", "tremor", "push")


@dataclass(frozen=True)
class DisturbanceEpisode:
    kind: str
    start_s: float
    duration_s: float
    size_nm: float

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"disturbance kind '{self.kind}' is not one of {list(KINDS)}")
        for name in ("start_s", "duration_s", "size_nm"):
            v = getattr(self, name)
            if not math.isfinite(v):
                raise ValueError(f"disturbance {name} must be finite, got {v}")
        if self.start_s < 0 or self.duration_s <= 0 or self.size_nm < 0:
            raise ValueError(f"disturbance episode {self}: start >= 0, duration > 0 and size >= 0 needed")

    @property
    def end_s(self) -> float:
        return self.start_s + self.duration_s


def parse_episodes(spec: str) -> list[DisturbanceEpisode]:
    """Episodes from ``"kind start_s duration_s size_nm; ..."`` ('' = none).

    Example: ``"twitch 3.0 1.0 2.0; tremor 6.0 1.5 1.0; push 10.5 2.0 2.0"``.
    """
    episodes = []
    for part in (spec or "").replace("\n", ";").split(";"):
        fields = part.replace(",", " ").split()
        if not fields:
            continue
        if len(fields) != 4:
            raise ValueError(f"disturbance episode '{part.strip()}': expected 'kind start_s duration_s size_nm'")
        kind, *nums = fields
        try:
            start, duration, size = (float(x) for x in nums)
        except ValueError as exc:
            raise ValueError(f"disturbance episode '{part.strip()}': {exc}") from exc
        episodes.append(DisturbanceEpisode(kind, start, duration, size))
    return sorted(episodes, key=lambda e: e.start_s)


def _ramp(t: float, start: float, end: float, ramp: float) -> float:
    """Raised-cosine envelope: 0 outside [start, end], 1 inside after the ramps."""
    if t < start or t >= end:
        return 0.0
    if ramp <= 0:
        return 1.0
    r = min(ramp, 0.5 * (end - start))
    if t < start + r:
        return 0.5 - 0.5 * math.cos(math.pi * (t - start) / r)
    if t > end - r:
        return 0.5 - 0.5 * math.cos(math.pi * (end - t) / r)
    return 1.0


@dataclass
class _Realised:
    episode: DisturbanceEpisode
    amplitude: float
    pulses: list[tuple[float, float]]   # twitch: (time, signed amplitude)
    frequency_hz: float = 0.0
    phase: float = 0.0


class DisturbanceModel:
    """The joint torque of a list of episodes (see the module docstring)."""

    def __init__(self, episodes: list[DisturbanceEpisode], n_joints: int, joint: int = 0, seed: int = 0,
                 scale: float = 1.0, size_jitter: float = 0.2, twitch_pulse_s: float = 0.05,
                 twitch_rate_hz: float = 3.0, tremor_hz: tuple[float, float] = (5.0, 7.0), ramp_s: float = 0.15,
                 push_velocity_scale: float = 0.02) -> None:
        if not 0 <= joint < n_joints:
            raise ValueError(f"disturbance joint {joint} is not one of the robot's {n_joints} joints")
        if not (scale >= 0 and 0 <= size_jitter < 1 and twitch_pulse_s > 0 and twitch_rate_hz > 0
                and 0 < tremor_hz[0] <= tremor_hz[1] and ramp_s >= 0 and push_velocity_scale > 0):
            raise ValueError("disturbance: scale >= 0, 0 <= jitter < 1, positive pulse, rate, frequencies "
                             "and velocity scale, ramp >= 0 needed")
        self.episodes = list(episodes)
        self.n = n_joints
        self.joint = joint
        self.scale = float(scale)
        self.pulse_s = float(twitch_pulse_s)
        self.ramp_s = float(ramp_s)
        self.v0 = float(push_velocity_scale)
        rng = np.random.default_rng([int(seed), 0xD15])
        self.realised: list[_Realised] = []
        for ep in self.episodes:
            amp = ep.size_nm * self.scale * float(rng.uniform(1 - size_jitter, 1 + size_jitter))
            r = _Realised(ep, amp, [])
            if ep.kind == "twitch":
                span = max(ep.duration_s - self.pulse_s, 0.0)
                count = max(1, int(rng.poisson(twitch_rate_hz * ep.duration_s)))
                times = np.sort(rng.uniform(0.0, span, count)) + ep.start_s
                for t in times:
                    a = ep.size_nm * self.scale * float(rng.uniform(1 - size_jitter, 1 + size_jitter))
                    r.pulses.append((float(t), a * float(rng.choice((-1.0, 1.0)))))
            elif ep.kind == "tremor":
                r.frequency_hz = float(rng.uniform(*tremor_hz))
                r.phase = float(rng.uniform(0.0, 2 * math.pi))
            self.realised.append(r)

    @property
    def active_any(self) -> bool:
        return bool(self.episodes) and self.scale > 0

    def scalar(self, t: float, v: float) -> float:
        total = 0.0
        for r in self.realised:
            ep = r.episode
            if t < ep.start_s or t >= ep.end_s:
                continue
            if ep.kind == "twitch":
                for tp, a in r.pulses:
                    if tp <= t < tp + self.pulse_s:
                        total += a * math.sin(math.pi * (t - tp) / self.pulse_s)
            elif ep.kind == "tremor":
                env = _ramp(t, ep.start_s, ep.end_s, self.ramp_s)
                total += env * r.amplitude * math.sin(2 * math.pi * r.frequency_hz * (t - ep.start_s) + r.phase)
            else:  # push against the motion
                env = _ramp(t, ep.start_s, ep.end_s, self.ramp_s)
                total -= env * r.amplitude * math.tanh(v / self.v0)
        return total

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Joint torque (n,) at time t with the joints at (q, q̇)."""
        tau = np.zeros(self.n)
        if self.realised:
            tau[self.joint] = self.scalar(t, float(v[self.joint]))
        return tau

    def describe(self) -> list[dict[str, float | str]]:
        """The episodes as recorded in the bag (nominal size × scale and the realised amplitude)."""
        return [{"kind": r.episode.kind, "start_s": r.episode.start_s, "duration_s": r.episode.duration_s,
                 "size_nm": r.episode.size_nm * self.scale, "amplitude_nm": r.amplitude,
                 "pulses": len(r.pulses), "frequency_hz": r.frequency_hz} for r in self.realised]
