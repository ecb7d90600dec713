"""Compare sessions: one table of the indices across bags (plain Python).

One row per bag and joint: the tracking and torque indices, ROM, patient
torque, peak interaction force, deadline misses, saturations and faults —
e.g. the four interpolation methods run on one patient, or one patient's
sessions over weeks. :func:`compare_bags` analyses every bag (a bag that
cannot be analysed is named with its reason, the others still compared).
"""
from __future__ import annotations

import csv
import io
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypedDict

from rehab_analysis.bag_analysis import AnalysisError, analyze_bag
from rehab_analysis.results import BagAnalysis
from rehab_analysis.text import fmt, table

__all__ = ["COLUMNS", "Comparison", "compare_bags", "format_comparison"]

#: (header, key of per_joint or a function of (result, joint), format)
COLUMNS: list[tuple[str, Any, str]] = [
    ("MAE [rad]", "mae_rad", ".5f"),
    ("RMS [rad]", "rms_rad", ".5f"),
    ("SAE [rad]", "sae_rad", ".4f"),
    ("MAE after [rad]", "mae_after_rad", ".5f"),
    ("MAT [Nm]", "mat_nm", ".3f"),
    ("MART [Nm/s]", "mart_nm_s", ".1f"),
    ("MART0.1s [Nm/s]", "mart_0p1s_nm_s", ".2f"),
    ("ROM [rad]", "rom_rad", ".4f"),
    ("patient rms [Nm]", "patient_torque_rms_nm", ".3f"),
]


class SessionFigures(TypedDict):
    """The session-wide figures on each of a session's rows."""

    duration_s: float
    samples: int
    peak_force_n: float | None
    deadline_misses: int | None
    lockstep_timeouts: int | None
    saturations: int | None
    faults: int | None
    messages: int | None


def _session_figures(result: BagAnalysis) -> SessionFigures:
    peaks = [f["force_peak_n"] for f in result["forces"].values() if f["force_peak_n"] is not None]
    peak = max((float(p) for p in peaks if isinstance(p, (int, float))), default=None)
    safety = result["safety"]
    return {
        "duration_s": result["duration_s"],
        "samples": result["samples"],
        "peak_force_n": peak,
        "deadline_misses": safety["deadline_misses"] if safety else None,
        "lockstep_timeouts": safety["lockstep_timeouts"] if safety else None,
        "saturations": safety["saturations"] if safety else None,
        "faults": result["faults"],
        #: messages in the bag's storage (what was read, not what metadata.yaml lists)
        "messages": result.get("messages"),
    }


@dataclass
class Comparison:
    """Rows of the comparison and the bags that could not be analysed."""

    rows: list[dict[str, Any]] = field(default_factory=list)
    errors: dict[str, str] = field(default_factory=dict)
    after_s: float = 9.0
    #: bag -> what its reading found (counts unlike metadata.yaml's, skipped topics, log time used, ...)
    warnings: dict[str, list[str]] = field(default_factory=dict)


def compare_bags(bags: Sequence[Path | str], after_s: float = 9.0, labels: Sequence[str] | None = None) -> Comparison:
    """Analyse each bag and collect one row per bag and joint."""
    out = Comparison(after_s=after_s)
    names = list(labels) if labels else [Path(b).name for b in bags]
    for bag, label in zip(bags, names, strict=False):
        try:
            result = analyze_bag(bag, after_s, require_reference=False)
        except AnalysisError as exc:
            out.errors[str(bag)] = str(exc)
            continue
        if result.get("warnings"):
            out.warnings[str(bag)] = list(result["warnings"])
        session = _session_figures(result)
        for j in result["joints"] or result["all_joints"]:
            pj: Mapping[str, object] = result["per_joint"].get(j) or {}
            out.rows.append({"session": label, "bag": str(bag), "joint": j,
                             **{key: pj.get(key) for _, key, _ in COLUMNS}, **session,
                             "missing": len(result.get("missing", []))})
    return out


def _headers(after_s: float) -> list[tuple[str, str, str]]:
    cols = [(h.replace("after", f"t>={after_s:g}s"), k, f) for h, k, f in COLUMNS]
    cols += [("peak |F| [N]", "peak_force_n", ".2f"), ("misses", "deadline_misses", "d"),
             ("timeouts", "lockstep_timeouts", "d"), ("saturated", "saturations", "d"), ("faults", "faults", "d"),
             ("duration [s]", "duration_s", ".3f")]
    return cols


def format_comparison(cmp: Comparison) -> str:
    """The comparison as a text table (session-wide figures on each session's first row).

    Bags that could not be analysed are in ``cmp.errors``, not in the table.
    """
    cols = _headers(cmp.after_s)
    rows = []
    last = None
    for r in cmp.rows:
        first = r["session"] != last
        last = r["session"]
        cells = [r["session"] if first else "", r["joint"]]
        for _h, k, spec in cols:
            session_wide = k in ("peak_force_n", "deadline_misses", "lockstep_timeouts", "saturations", "faults",
                                 "duration_s")
            if k == "faults" and r[k] is None:
                cells.append("unknown" if first else "")  # no /diagnostics in the bag
                continue
            cells.append(fmt(r[k], spec) if (first or not session_wide) else "")
        rows.append(cells)
    return table(["session", "joint"] + [h for h, _, _ in cols], rows, left=(0, 1)) if rows else ""


def comparison_csv(cmp: Comparison) -> str:
    """One CSV line per bag and joint (SI units in the header names)."""
    buf = io.StringIO()
    keys = ["session", "bag", "joint"] + [k for _, k, _ in _headers(cmp.after_s)] + ["samples", "missing"]
    w = csv.DictWriter(buf, fieldnames=keys, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in cmp.rows:
        w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in keys})
    return buf.getvalue()
