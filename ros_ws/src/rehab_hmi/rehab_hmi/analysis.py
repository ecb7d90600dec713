"""Session analysis: pan2013 / zhang2011 tracking and torque indices of a bag.

:func:`analyze_bag` loads a recorded session (:func:`~rehab_hmi.bag_reader.load_session`),
pairs ``/joint_states`` and ``/rehab/reference`` samples with the same stamp
(exact integer nanoseconds), takes e = q − qd, and τ from ``/rehab/command``
at the same stamps (the command carries the stamp of the state it answers),
or ``JointState.effort`` when the bag has no command topic. The indices are
those of :mod:`rehab_hmi.core.metrics`; time in them runs from the first
paired sample, so ``after_s`` is measured from the start of the session.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .bag_reader import (
    COMMAND_TOPIC,
    JOINT_STATES_TOPIC,
    REFERENCE_TOPIC,
    BagReadError,
    Session,
    load_session,
)
from .core import metrics

__all__ = ["AnalysisError", "analyze_bag", "analyze_session", "format_summary"]

#: diagnostic_msgs/DiagnosticStatus.ERROR
DIAG_ERROR = 2


class AnalysisError(Exception):
    """The bag cannot be analysed (not a bag, empty, topics missing, ...)."""


def _unique_first(ns: NDArray[np.int64]) -> tuple[NDArray[np.int64], NDArray[np.intp]]:
    """Distinct stamps and the index of their first message."""
    values, first = np.unique(ns, return_index=True)
    return values, first


def _require(session: Session, topic: str, what: str) -> None:
    count = session.topics.get(topic)
    if count is None:
        have = ", ".join(sorted(session.topics)) or "none"
        raise AnalysisError(
            f"bag {session.path} has no {topic} topic ({what}); its topics: {have}"
        )
    if count == 0:
        raise AnalysisError(f"bag {session.path} has a {topic} topic but no messages on it")


def _opt(values: Any) -> float | None:
    value = float(values[0])
    return value if math.isfinite(value) else None


def analyze_session(session: Session, after_s: float = 9.0) -> dict[str, Any]:
    """Indices of an already loaded :class:`~rehab_hmi.bag_reader.Session`.

    See :func:`analyze_bag` for the result.
    """
    if session.message_count == 0:
        raise AnalysisError(f"bag {session.path} is empty: it contains no messages")
    _require(session, JOINT_STATES_TOPIC, "sensor_msgs/msg/JointState")
    _require(session, REFERENCE_TOPIC, "rehab_msgs/msg/Reference")

    state_ns, si = _unique_first(session.state_ns)
    ref_ns, ri = _unique_first(session.ref_ns)
    common, cs, cr = np.intersect1d(state_ns, ref_ns, assume_unique=True, return_indices=True)
    if common.size == 0:
        raise AnalysisError(
            f"bag {session.path}: no {REFERENCE_TOPIC} stamp equals a {JOINT_STATES_TOPIC} "
            "stamp; a reference must carry the stamp of the plant step it is for"
        )
    si, ri = si[cs], ri[cr]

    # Joints: those of /joint_states that the reference gives.
    qd_all = session.qd[ri]
    cols = [j for j in range(len(session.joint_names)) if np.any(np.isfinite(qd_all[:, j]))]
    if not cols:
        raise AnalysisError(
            f"bag {session.path}: {REFERENCE_TOPIC} names none of the joints of "
            f"{JOINT_STATES_TOPIC} ({', '.join(session.joint_names) or 'none'})"
        )
    joints = [session.joint_names[j] for j in cols]
    e = session.q[si][:, cols] - qd_all[:, cols]

    if session.topics.get(COMMAND_TOPIC):
        cmd_ns, ci = _unique_first(session.cmd_ns)
        _, ca, cc = np.intersect1d(common, cmd_ns, assume_unique=True, return_indices=True)
        if ca.size == 0:
            raise AnalysisError(
                f"bag {session.path}: no {COMMAND_TOPIC} stamp equals a paired state stamp; "
                "an effort command must carry the stamp of the JointState it answers"
            )
        tau = np.full(e.shape, np.nan)
        tau[ca] = session.tau[ci[cc]][:, cols]
        torque_source = COMMAND_TOPIC
    else:
        tau = session.effort_applied[si][:, cols]
        torque_source = f"{JOINT_STATES_TOPIC} effort"

    t_ns = common - common[0]
    t = t_ns * 1e-9
    per_joint: dict[str, dict[str, float | None]] = {}
    torque_samples: dict[str, int] = {}
    for j, name in enumerate(joints):
        ok_e = np.isfinite(e[:, j])
        te, ej = t[ok_e], e[ok_e, j]
        ok_t = np.isfinite(tau[:, j])
        tt, tj = t[ok_t], tau[ok_t, j]
        torque_samples[name] = int(ok_t.sum())
        row: dict[str, float | None] = {
            "mae_rad": _opt(metrics.mae(ej)),
            "sae_rad": _opt(metrics.sae(ej)),
            "rms_rad": _opt(metrics.rms(ej)),
            "mae_after_rad": (
                _opt(metrics.mae_after(te, ej, after_s)) if np.any(te >= after_s) else None
            ),
            "mat_nm": _opt(metrics.mat(tj)) if tj.size else None,
            "mart_nm_s": _opt(metrics.mart(tt, tj)) if tj.size >= 2 else None,
            "mart_0p1s_nm_s": (
                _opt(metrics.mart_window(tt, tj, 0.1))
                if tj.size >= 2 and tt[-1] - tt[0] >= 0.1 - 1e-9
                else None
            ),
        }
        per_joint[name] = row

    faults = sum(1 for _, level, _, _ in session.diagnostics if level == DIAG_ERROR)
    return {
        "bag": str(session.path),
        "duration_s": float(t_ns[-1]) * 1e-9,
        "samples": int(common.size),
        "joints": joints,
        "per_joint": per_joint,
        "after_s": after_s,
        "topics": dict(session.topics),
        "faults": faults,
        "t0_s": float(common[0]) * 1e-9,
        "torque_source": torque_source,
        "torque_samples": torque_samples,
    }


def analyze_bag(path: Path | str, after_s: float = 9.0) -> dict[str, Any]:
    """Tracking and torque indices of one recorded session.

    Args:
        path: rosbag2 bag directory (MCAP or SQLite).
        after_s: start of the ``mae_after_rad`` window, from the first
            paired sample [s] (zhang2011 checks |e| after t = 9 s).

    Returns:
        ``{"bag", "duration_s" (first to last paired sample), "samples"
        (paired state/reference samples), "joints", "per_joint": {joint:
        {mae_rad, sae_rad, rms_rad, mae_after_rad, mat_nm, mart_nm_s,
        mart_0p1s_nm_s}}, "after_s", "topics" (message counts), "faults"
        (/diagnostics statuses at level ERROR), "t0_s" (stamp of the first
        paired sample), "torque_source", "torque_samples" (per joint)}``.
        An index with no data (no samples after ``after_s``, no torque for a
        joint, less than 0.1 s of torque) is None.

    Raises:
        AnalysisError: the path is not a bag, the bag is empty, or
            /joint_states or /rehab/reference is missing or unpaired.
    """
    try:
        session = load_session(path)
    except BagReadError as exc:
        raise AnalysisError(str(exc)) from exc
    return analyze_session(session, after_s)


def _fmt(value: float | None, spec: str) -> str:
    return "-" if value is None else format(value, spec)


def format_summary(result: dict[str, Any]) -> str:
    """A small table of :func:`analyze_bag`'s result, one row per joint."""
    head = (
        f"{result['bag']}: {result['samples']} samples, {result['duration_s']:.3f} s, "
        f"faults {result['faults']}, torque from {result.get('torque_source', '?')}"
    )
    cols = [
        ("joint", None, ""),
        ("MAE [rad]", "mae_rad", ".5f"),
        ("SAE [rad]", "sae_rad", ".4f"),
        ("RMS [rad]", "rms_rad", ".5f"),
        (f"MAE t>={result['after_s']:g}s", "mae_after_rad", ".5f"),
        ("MAT [Nm]", "mat_nm", ".3f"),
        ("MART [Nm/s]", "mart_nm_s", ".1f"),
        ("MART0.1s [Nm/s]", "mart_0p1s_nm_s", ".2f"),
    ]
    rows = [[c[0] for c in cols]]
    for name in result["joints"]:
        idx = result["per_joint"][name]
        rows.append([name] + [_fmt(idx[key], spec) for _, key, spec in cols[1:]])
    widths = [max(len(r[k]) for r in rows) for k in range(len(cols))]
    lines = [head]
    for i, r in enumerate(rows):
        cells = [r[0].ljust(widths[0])] + [c.rjust(w) for c, w in zip(r[1:], widths[1:])]
        lines.append("  ".join(cells))
        if i == 0:
            lines.append("  ".join("-" * w for w in widths))
    return "\n".join(lines)
