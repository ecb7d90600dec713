"""Plain-text rendering of a session analysis (``rehab analyze``, ``rehab compare``)."""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from rehab_analysis.results import BagAnalysis
from rehab_contracts.topics import DIAGNOSTICS

__all__ = ["by_source", "faults_text", "fmt", "format_analysis", "format_missing", "format_summary", "table", "time_line"]

SEGMENT_TITLES = {
    "method": "interpolation method",
    "repetition": "repetition",
    "law": "controller law",
    "mode": "exercise mode",
    "episode": "disturbance episode",
    "disturbance": "disturbance level (PSTIL)",
    "safety": "safety state",
}


def fmt(value: Any, spec: str = ".4g") -> str:
    """A number with ``spec``, '-' for None."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, (int, float)):
        return format(value, spec)
    return str(value)


def table(headers: Sequence[str], rows: Sequence[Sequence[str]], indent: str = "",
          left: Sequence[int] = (0,)) -> str:
    """Columns padded to their widest cell; columns ``left`` left-aligned, the rest right."""
    allrows = [list(headers)] + [list(r) for r in rows]
    widths = [max(len(r[k]) for r in allrows) for k in range(len(headers))]
    out = []
    for i, r in enumerate(allrows):
        cells = [c.ljust(w) if k in left else c.rjust(w) for k, (c, w) in enumerate(zip(r, widths, strict=False))]
        out.append(indent + "  ".join(cells).rstrip())
        if i == 0:
            out.append(indent + "  ".join("-" * w for w in widths))
    return "\n".join(out)


def _rom_table(result: BagAnalysis) -> str:
    rows = []
    for j in result.get("all_joints", result["joints"]):
        pj: Mapping[str, Any] = result["per_joint"].get(j) or {}
        rows.append([j, fmt(pj.get("rom_rad"), ".4f"), fmt(pj.get("rom_min_rad"), ".4f"),
                     fmt(pj.get("rom_max_rad"), ".4f"), fmt(pj.get("velocity_peak_rad_s"), ".3f")])
    return table(["joint", "ROM [rad]", "min [rad]", "max [rad]", "peak |qdot| [rad/s]"], rows)


def _torque_table(result: BagAnalysis) -> str:
    rows = []
    for j in result.get("all_joints", result["joints"]):
        tq: Mapping[str, Any] = result["torques"].get(j) or {}
        robot = tq.get("applied") or tq.get("command") or {}
        patient = tq.get("patient") or {}
        est = tq.get("patient_estimated") or {}
        rows.append([j, fmt(robot.get("peak_nm"), ".2f"), fmt(robot.get("rms_nm"), ".2f"),
                     fmt(patient.get("peak_nm"), ".2f"), fmt(patient.get("rms_nm"), ".2f"),
                     fmt(est.get("rms_nm"), ".2f"), fmt(tq.get("robot_work_j"), ".2f"),
                     fmt(tq.get("patient_work_j"), ".2f")])
    return table(["joint", "robot peak [Nm]", "robot rms", "patient peak [Nm]", "patient rms",
                  "patient est. rms", "robot work [J]", "patient work [J]"], rows)


def _forces(result: BagAnalysis) -> list[str]:
    lines = []
    forces = result.get("forces") or {}
    if forces:
        rows = [[t, str(f["samples"]), fmt(f["force_peak_n"], ".2f"), fmt(f["force_mean_n"], ".2f"),
                 " ".join(fmt(x, ".1f") for x in f["force_axis_peak_n"]), fmt(f["torque_peak_nm"], ".2f")]
                for t, f in forces.items()]
        lines.append(table(["sensor", "samples", "peak |F| [N]", "mean |F| [N]", "peak |Fx Fy Fz| [N]",
                            "peak |M| [Nm]"], rows))
    inter = result.get("interaction")
    if inter:
        share = inter["share"]
        lines.append(
            f"/rehab/interaction: measured F peak {fmt(inter['measured_force_peak_n'], '.2f')} N, "
            f"mean {fmt(inter['measured_force_mean_n'], '.2f')} N; static Fs mean "
            f"{fmt(inter['static_force_mean_n'], '.2f')} N; voluntary |Fv| peak "
            f"{fmt(inter['voluntary_force_peak_n'], '.2f')} N, mean {fmt(inter['voluntary_force_mean_n'], '.2f')} N; "
            f"assist {share['assist']:.0%}, resist {share['resist']:.0%}")
    return lines


def _safety(result: BagAnalysis) -> list[str]:
    lines = []
    s = result.get("safety")
    if s:
        sources = ", ".join(f"{n} (final {v['final_state']})" for n, v in s["sources"].items())
        lines.append(
            f"safety: {s['messages']} status messages from {sources}; deadline misses {s['deadline_misses']}, "
            f"lockstep timeouts {s['lockstep_timeouts']}, rejected commands {s['rejected_commands']}, "
            f"saturated steps {s['saturations']}; e-stops {s['estops']}, safe holds {s['safe_holds']}")
        for e in s["events"][:20]:
            reason = f": {e['reason']}" if e["reason"] else ""
            lines.append(f"  {e['t_s']:9.3f} s  {e['source']}: {e['state']}{' (latched)' if e['latched'] else ''}"
                         f"{reason}")
        if len(s["events"]) > 20:
            lines.append(f"  ... {len(s['events']) - 20} more events (--json has them all)")
    d = result.get("diagnostics")
    if d and d["messages"]:
        lines.append(f"diagnostics: {d['messages']} statuses, {d['errors']} errors, {d['warnings']} warnings")
        for item in d["by_name"][:10]:
            level = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}.get(item["level"], str(item["level"]))
            lines.append(f"  {level:<5} x{item['count']:<5} {item['name']}: {item['message']}")
    return lines


def _segments(result: BagAnalysis, detail: bool) -> list[str]:
    lines = []
    joints = result["joints"] or result.get("all_joints", [])
    for kind, seg in (result.get("segments") or {}).items():
        title = SEGMENT_TITLES.get(kind, kind)
        lines.append(f"by {title} ({seg['source']}): {seg['count']} segment(s)"
                     + (" (list truncated)" if seg["truncated"] else ""))
        items = seg["segments"] if detail else list(seg["by_label"].values())
        headers = ["label", "from [s]" if detail else "segments", "duration [s]", "samples", "joint",
                   "MAE [rad]", "RMS [rad]", "MAT [Nm]", "ROM [rad]"]
        rows = []
        for it in items:
            for k, j in enumerate(joints):
                pj = it["per_joint"].get(j, {})
                head = [it["label"], fmt(it["start_s"], ".3f") if detail else str(it["segments"]),
                        fmt(it["duration_s"], ".3f"), str(it["samples"])] if k == 0 else ["", "", "", ""]
                rows.append(head + [j, fmt(pj.get("mae_rad"), ".5f"), fmt(pj.get("rms_rad"), ".5f"),
                                    fmt(pj.get("mat_nm"), ".2f"), fmt(pj.get("rom_rad"), ".4f")])
        lines.append(table(headers, rows, indent="  ", left=(0, 4)))
    return lines


def by_source(time: dict[str, str]) -> dict[str, list[str]]:
    """The topics per time source (:class:`~rehab_bag.reader.TimeCheck`)."""
    by: dict[str, list[str]] = {}
    for topic, source in time.items():
        by.setdefault(source, []).append(topic)
    return by


def time_line(time: dict[str, str]) -> str:
    """Which time each topic read was placed at, topics of one source on one line."""
    return "time: " + "; ".join(f"{source}: {', '.join(topics)}" for source, topics in by_source(time).items())


def format_missing(result: BagAnalysis) -> str:
    """The figures the bag lacks the topics for, one line each ('' if none)."""
    missing = result.get("missing") or []
    if not missing:
        return ""
    lines = ["this bag lacks the topics for:"]
    for m in missing:
        lines.append(f"  - {m['figure']}: needs {m['needs']} ({m['why']})")
    return "\n".join(lines)


def format_analysis(result: BagAnalysis, segments_detail: bool = False) -> str:
    """The whole analysis as text: indices, ROM and torques, forces, safety, segments, missing figures."""
    parts = [format_summary(result)] if result["joints"] else [
        f"{result['bag']}: {result['samples']} samples, {result['duration_s']:.3f} s, faults {faults_text(result['faults'])}"]
    parts.append(f"timeline: {result.get('timeline', '')}; {result.get('messages', '?')} messages, "
                 f"storage {result.get('storage') or '?'}")
    if result.get("time"):
        parts.append(time_line(result["time"]))
    parts.append("")
    parts.append("range of motion")
    parts.append(_rom_table(result))
    parts.append("")
    parts.append("torques: robot (applied motor torque) and patient (voluntary; est. = the controller's "
                 "estimate), work = sum of tau * qdot * dt")
    parts.append(_torque_table(result))
    force_lines = _forces(result)
    if force_lines:
        parts.append("")
        parts.append("interaction forces")
        parts.extend(force_lines)
    safety = _safety(result)
    if safety:
        parts.append("")
        parts.extend(safety)
    seg = _segments(result, segments_detail)
    if seg:
        parts.append("")
        parts.append("segments" + (" (every segment)" if segments_detail else " (totals per label; --segments lists each)"))
        parts.extend(seg)
    for note in result.get("notes") or []:
        parts.append(f"note: {note}")
    missing = format_missing(result)
    if missing:
        parts.append("")
        parts.append(missing)
    return "\n".join(parts)


def _fmt(value: object, spec: str) -> str:
    return "-" if value is None or (isinstance(value, float) and math.isnan(value)) else format(value, spec)


def faults_text(faults: int | None) -> str:
    """The fault count, or that it is unknown (a bag without /diagnostics)."""
    return f"unknown (no {DIAGNOSTICS})" if faults is None else str(faults)


def format_summary(result: BagAnalysis) -> str:
    """A small table of :func:`analyze_bag`'s result, one row per joint."""
    head = (
        f"{result['bag']}: {result['samples']} samples, {result['duration_s']:.3f} s, "
        f"faults {faults_text(result['faults'])}, torque from {result.get('torque_source', '?')}"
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
        idx: Mapping[str, object] = result["per_joint"][name]
        rows.append([name] + [_fmt(idx[str(key)], spec) for _, key, spec in cols[1:]])
    widths = [max(len(r[k]) for r in rows) for k in range(len(cols))]
    lines = [head]
    for i, r in enumerate(rows):
        cells = [r[0].ljust(widths[0])] + [c.rjust(w) for c, w in zip(r[1:], widths[1:], strict=False)]
        lines.append("  ".join(cells))
        if i == 0:
            lines.append("  ".join("-" * w for w in widths))
    return "\n".join(lines)
