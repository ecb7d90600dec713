"""The tracking and torque indices of pan2013 (Tables 2-3) and zhang2011, per joint, in chunks.

This is the one place they are computed; the batch functions of
:mod:`rehab_analysis.metrics`, the per-segment figures of
:mod:`rehab_analysis.segments`, the session analysis
(:mod:`rehab_analysis.session_analyzer`) and the reproductions all feed these
accumulators. Built on the streaming primitives of
:mod:`rehab_analysis.streaming`.

- tracking, on e = q − qd [rad]: MAE max |e|, SAE Σ|e| over the samples (it
  scales with the sampling rate), RMS sqrt(mean e²), and MAE over t ≥
  ``after_s`` (zhang2011 checks |e| < 0.005 rad after t = 9 s, Figs. 5-6);
- torque, on τ [N m]: MAT max |τ|, MART max |Δτ/Δt| over consecutive samples,
  0.1 s MART max |τ(t + 0.1) − τ(t)| / 0.1 (pan2013 Table 3), and RMS.

Arrays are (n, J) (a 1-D array is one joint), times [s] (n,), strictly
increasing across chunks. NaN/inf samples are skipped per joint (a joint a
message did not carry); an index without samples is None.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rehab_analysis.streaming import RateMax, RunningStats, WindowRateMax

__all__ = ["TorqueIndices", "TorqueResult", "TrackingIndices", "TrackingResult", "as_joints"]


def as_joints(x: ArrayLike, joints: int) -> NDArray[np.float64]:
    """``x`` as a float (n, joints) array (a 1-D array is one joint)."""
    a = np.asarray(x, dtype=np.float64)
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2 or a.shape[1] != joints:
        raise ValueError(f"expected shape (n, {joints}), got {a.shape}")
    return a


@dataclass(frozen=True)
class TrackingResult:
    """Tracking indices per joint [rad]; None where a joint had no sample."""

    mae_rad: list[float | None]
    sae_rad: list[float | None]
    rms_rad: list[float | None]
    #: max |e| over t ≥ after_s (None without such a sample, or without after_s)
    mae_after_rad: list[float | None]
    samples: list[int]


class TrackingIndices:
    """MAE, SAE, RMS and MAE after ``after_s`` of the error e = q − qd, per joint."""

    def __init__(self, joints: int, after_s: float | None = None) -> None:
        self.joints = joints
        self.after_s = after_s
        self.err = [RunningStats() for _ in range(joints)]
        self.err_after = [RunningStats() for _ in range(joints)]

    def add(self, e: ArrayLike, t: ArrayLike | None = None) -> None:
        """Errors (n, J) [rad] at times ``t`` [s] (needed only with ``after_s``)."""
        e = as_joints(e, self.joints)
        after = None
        if self.after_s is not None:
            if t is None:
                raise ValueError("TrackingIndices with after_s needs the sample times")
            after = np.asarray(t, dtype=np.float64) >= self.after_s
        for j in range(self.joints):
            self.err[j].add(e[:, j])
            if after is not None and after.any():
                self.err_after[j].add(e[after, j])

    def merge(self, other: TrackingIndices) -> None:
        """Add another accumulator's samples (same joints and ``after_s``) to this one."""
        for mine, theirs in zip(self.err + self.err_after, other.err + other.err_after, strict=True):
            mine.merge(theirs)

    def result(self) -> TrackingResult:
        return TrackingResult(
            mae_rad=[s.peak for s in self.err],
            sae_rad=[s.sum_abs if s.n else None for s in self.err],
            rms_rad=[s.rms for s in self.err],
            mae_after_rad=[s.peak for s in self.err_after],
            samples=[s.n for s in self.err],
        )


@dataclass(frozen=True)
class TorqueResult:
    """Torque indices per joint; None where a joint had too few samples."""

    mat_nm: list[float | None]
    mart_nm_s: list[float | None]
    mart_0p1s_nm_s: list[float | None]
    rms_nm: list[float | None]
    samples: list[int]


class TorqueIndices:
    """MAT, MART, windowed MART (pan2013's 0.1 s) and RMS of a torque, per joint.

    :meth:`restart` marks a break in the samples (the next run of a segment):
    no rate or window pairs samples across it.
    """

    def __init__(self, joints: int, window_s: float = 0.1) -> None:
        if not (np.isfinite(window_s) and window_s > 0):
            raise ValueError(f"window_s must be positive, got {window_s}")
        self.joints = joints
        self.window_s = window_s
        self.tau = [RunningStats() for _ in range(joints)]
        self.rate = [RateMax() for _ in range(joints)]
        self.window = [WindowRateMax(window_s) for _ in range(joints)]

    def add(self, t: ArrayLike, tau: ArrayLike) -> None:
        """Torques (n, J) [N m] at times ``t`` [s]."""
        tau = as_joints(tau, self.joints)
        t = np.asarray(t, dtype=np.float64)
        for j in range(self.joints):
            self.tau[j].add(tau[:, j])
            self.rate[j].add(t, tau[:, j])
            self.window[j].add(t, tau[:, j])

    def restart(self) -> None:
        for r, w in zip(self.rate, self.window, strict=True):
            r.restart()
            w.restart()

    def result(self) -> TorqueResult:
        return TorqueResult(
            mat_nm=[s.peak for s in self.tau],
            mart_nm_s=[r.result for r in self.rate],
            mart_0p1s_nm_s=[w.result for w in self.window],
            rms_nm=[s.rms for s in self.tau],
            samples=[s.n for s in self.tau],
        )
