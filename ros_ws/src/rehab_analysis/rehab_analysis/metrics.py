"""Tracking and torque indices of pan2013 (Table 2) and zhang2011 on whole arrays.

The batch front of :mod:`rehab_analysis.indices`: each function checks its
arrays and feeds them, as one chunk, to the same accumulators the session
analysis feeds chunk by chunk, so a batch figure and a streamed one are the
same computation.

Conventions: ``t`` is time [s], shape (N,), strictly increasing; ``e`` is the
position error q − qd [rad] and ``tau`` the joint torque [N m], both shape
(N, J) (a 1-D array is one joint). Every index is returned per joint as a
numpy array of shape (J,).

- MAE: max |e|                      (pan2013; zhang2011's check uses it after t = 9 s)
- SAE: Σ |e| over the samples       (pan2013; it scales with the sampling rate, 1 kHz here)
- RMS: sqrt(mean e²)
- MAT: max |τ|
- MART: max |Δτ/Δt| over consecutive samples
- 0.1 s MART: max |τ(t + 0.1) − τ(t)| / 0.1

Empty arrays, NaN/inf values, mismatched shapes and non-increasing time all
raise ``ValueError`` with a message saying which.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rehab_analysis.indices import TorqueIndices, TorqueResult, TrackingIndices, TrackingResult

__all__ = [
    "INDEX_KEYS",
    "joint_indices",
    "mae",
    "mae_after",
    "mart",
    "mart_window",
    "mat",
    "rms",
    "sae",
]

#: Keys of :func:`joint_indices`, in order.
INDEX_KEYS: tuple[str, ...] = (
    "mae_rad",
    "sae_rad",
    "rms_rad",
    "mae_after_rad",
    "mat_nm",
    "mart_nm_s",
    "mart_0p1s_nm_s",
)

def _samples(x: ArrayLike, name: str) -> NDArray[np.float64]:
    """``x`` as a finite float (N, J) array with N ≥ 1."""
    a = np.asarray(x, dtype=np.float64)
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2:
        raise ValueError(f"{name} must have shape (N,) or (N, J), got {a.shape}")
    if a.shape[0] == 0 or a.shape[1] == 0:
        raise ValueError(f"{name} is empty (shape {a.shape}): no samples to evaluate")
    if not np.all(np.isfinite(a)):
        bad = int(np.count_nonzero(~np.isfinite(a)))
        raise ValueError(f"{name} contains {bad} NaN/inf value(s)")
    return a


def _time(t: ArrayLike, n: int, name: str = "t") -> NDArray[np.float64]:
    """``t`` as a finite, strictly increasing (n,) float array."""
    a = np.asarray(t, dtype=np.float64)
    if a.ndim != 1:
        raise ValueError(f"{name} must have shape (N,), got {a.shape}")
    if a.shape[0] == 0:
        raise ValueError(f"{name} is empty: no samples to evaluate")
    if a.shape[0] != n:
        raise ValueError(f"{name} has {a.shape[0]} samples but the data has {n}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains NaN/inf values")
    if a.shape[0] > 1 and not np.all(np.diff(a) > 0):
        raise ValueError(f"{name} must be strictly increasing")
    return a


def _tracking(e: NDArray[np.float64], t: NDArray[np.float64] | None = None,
              after_s: float | None = None) -> TrackingResult:
    acc = TrackingIndices(e.shape[1], after_s)
    acc.add(e, t)
    return acc.result()


def _torque(t: NDArray[np.float64], tau: NDArray[np.float64], window_s: float = 0.1) -> TorqueResult:
    acc = TorqueIndices(tau.shape[1], window_s)
    acc.add(t, tau)
    return acc.result()


def _check_after(t: NDArray[np.float64], after_s: float) -> None:
    if not np.isfinite(after_s):
        raise ValueError(f"after_s must be finite, got {after_s}")
    if not np.any(t >= after_s):
        raise ValueError(f"no samples at or after t = {after_s:g} s (the data ends at t = {t[-1]:g} s)")


def _check_pairs(n: int) -> None:
    if n < 2:
        raise ValueError("MART needs at least two samples")


def _check_window(window_s: float) -> None:
    if not (np.isfinite(window_s) and window_s > 0):
        raise ValueError(f"window_s must be positive, got {window_s}")


def _windowed(t: NDArray[np.float64], values: list[float | None], window_s: float) -> list[float | None]:
    if values[0] is None:
        raise ValueError(f"the data span {t[-1] - t[0]:g} s, shorter than the {window_s:g} s window")
    return values


def _array(values: list[float | None]) -> NDArray[np.float64]:
    return np.array(values, dtype=np.float64)


def mae(e: ArrayLike) -> NDArray[np.float64]:
    """Maximum absolute error max |e| per joint [rad]."""
    return _array(_tracking(_samples(e, "e")).mae_rad)


def sae(e: ArrayLike) -> NDArray[np.float64]:
    """Sum of absolute errors Σ |e| over the samples, per joint [rad]."""
    return _array(_tracking(_samples(e, "e")).sae_rad)


def rms(e: ArrayLike) -> NDArray[np.float64]:
    """Root mean square sqrt(mean e²) per joint [rad]."""
    return _array(_tracking(_samples(e, "e")).rms_rad)


def mae_after(t: ArrayLike, e: ArrayLike, after_s: float) -> NDArray[np.float64]:
    """max |e| over the samples with t ≥ ``after_s`` [rad].

    Raises:
        ValueError: no sample at or after ``after_s``.
    """
    a = _samples(e, "e")
    tt = _time(t, a.shape[0])
    _check_after(tt, after_s)
    return _array(_tracking(a, tt, after_s).mae_after_rad)


def mat(tau: ArrayLike) -> NDArray[np.float64]:
    """Maximum absolute torque max |τ| per joint [N m]."""
    a = _samples(tau, "tau")
    return _array(_torque(np.arange(a.shape[0], dtype=np.float64), a).mat_nm)


def mart(t: ArrayLike, tau: ArrayLike) -> NDArray[np.float64]:
    """Maximum absolute torque rate max |Δτ/Δt| over consecutive samples [N m/s].

    Raises:
        ValueError: fewer than two samples.
    """
    a = _samples(tau, "tau")
    tt = _time(t, a.shape[0])
    _check_pairs(a.shape[0])
    return _array(_torque(tt, a).mart_nm_s)


def mart_window(t: ArrayLike, tau: ArrayLike, window_s: float = 0.1) -> NDArray[np.float64]:
    """Windowed torque rate max |τ(t + w) − τ(t)| / w [N m/s] (pan2013's 0.1 s MART).

    τ(t + w) is the sample at or just after t + w (1 ns slack for float
    round-off); start samples with no sample that late are skipped. The
    difference is divided by the nominal window ``w``.

    Raises:
        ValueError: ``window_s`` not positive, or the data span less than it.
    """
    _check_window(window_s)
    a = _samples(tau, "tau")
    tt = _time(t, a.shape[0])
    return _array(_windowed(tt, _torque(tt, a, window_s).mart_0p1s_nm_s, window_s))


def joint_indices(
    t: ArrayLike, e: ArrayLike, tau: ArrayLike, after_s: float
) -> dict[str, list[float]]:
    """All indices per joint.

    Returns:
        ``{key: [value per joint]}`` for the keys of :data:`INDEX_KEYS`:
        ``mae_rad, sae_rad, rms_rad, mae_after_rad, mat_nm, mart_nm_s,
        mart_0p1s_nm_s``.

    Raises:
        ValueError: as the single-index functions (no sample after
        ``after_s``, fewer than two samples, a span shorter than 0.1 s).
    """
    ea = _samples(e, "e")
    ta = _samples(tau, "tau")
    if ea.shape != ta.shape:
        raise ValueError(f"e has shape {ea.shape} but tau has shape {ta.shape}")
    tt = _time(t, ea.shape[0])
    _check_after(tt, after_s)
    _check_pairs(ea.shape[0])
    tr, tq = _tracking(ea, tt, after_s), _torque(tt, ta)
    values = (tr.mae_rad, tr.sae_rad, tr.rms_rad, tr.mae_after_rad, tq.mat_nm, tq.mart_nm_s,
              _windowed(tt, tq.mart_0p1s_nm_s, 0.1))
    return {k: [float("nan") if x is None else float(x) for x in v] for k, v in zip(INDEX_KEYS, values, strict=True)}
