"""Session report: PNG plots and one self-contained HTML page (plots embedded as base64, tables).

:func:`write_report` analyses a bag (:func:`~rehab_analysis.bag_analysis.run_analysis`
with the thinned signals) and writes, into ``out_dir``:

- ``tracking.png``: desired vs actual position per joint;
- ``error.png``: tracking error e = q − qd per joint;
- ``torques.png``: robot torque (command and applied) and patient torque
  (simulated ground truth and the controller's estimate) per joint;
- ``forces.png``: interaction forces (|F| per force sensor, measured vs
  static pressing force, voluntary force);
- ``interpolation.png``: interpolation method and PSTIL ρ over time;
- ``modes.png``: the timeline of every segment kind (law, mode, method,
  repetition, disturbance, safety state);
- ``report.html``: all of the above plots inline and the analysis tables.

A plot whose topics the bag lacks is not drawn; the page says which and why.
Signals longer than the thinning capacity are drawn from evenly spaced samples
(the page says the stride); every index in the tables uses every sample.
"""
from __future__ import annotations

import base64
import html
import io
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rehab_analysis.bag_analysis import run_analysis
from rehab_analysis.report_plots import PLOTS, PLOTTERS, pyplot
from rehab_analysis.results import BagAnalysis
from rehab_analysis.text import SEGMENT_TITLES, by_source, faults_text, fmt
from rehab_contracts.topics import INTERACTION

__all__ = ["PLOTS", "Report", "write_report"]

@dataclass
class Report:
    """What :func:`write_report` wrote."""

    html: Path
    result: BagAnalysis
    plots: dict[str, Path] = field(default_factory=dict)
    #: plot name -> why it was not drawn
    skipped: dict[str, str] = field(default_factory=dict)


# ---------------------------------------------------------------------------
# HTML
# ---------------------------------------------------------------------------
_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Helvetica,Arial,sans-serif;margin:2em auto;max-width:1100px;
color:#222;padding:0 1em}
h1{font-size:1.5em}h2{font-size:1.2em;margin-top:1.8em;border-bottom:1px solid #ddd}
table{border-collapse:collapse;margin:.6em 0;font-size:.88em}
th,td{border:1px solid #ccc;padding:.25em .55em;text-align:right}th{background:#f3f3f3}
td:first-child,th:first-child{text-align:left}
img{max-width:100%;border:1px solid #eee;margin:.4em 0}
.note{color:#7a4b00;background:#fff6e0;padding:.4em .7em;border-left:3px solid #e0a000}
.small{color:#666;font-size:.85em}
"""


def _table(headers: list[str], rows: list[list[Any]]) -> str:
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in headers)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def _png_b64(path: Path) -> str:
    return base64.b64encode(path.read_bytes()).decode("ascii")


def _section_tracking(r: BagAnalysis, joints: list[str]) -> list[str]:
    """Tracking and torque indices, range of motion, robot and patient torque."""
    parts: list[str] = []
    parts.append("<h2>Tracking and torque indices</h2>")
    keys = [("MAE [rad]", "mae_rad", ".5f"), ("SAE [rad]", "sae_rad", ".4f"), ("RMS [rad]", "rms_rad", ".5f"),
            (f"MAE t&ge;{r['after_s']:g} s [rad]", "mae_after_rad", ".5f"), ("MAT [N m]", "mat_nm", ".3f"),
            ("MART [N m/s]", "mart_nm_s", ".1f"), ("MART 0.1 s [N m/s]", "mart_0p1s_nm_s", ".2f")]
    per_joint: dict[str, Mapping[str, Any]] = dict(r["per_joint"])
    rows: list[list[Any]] = [[j] + [fmt(per_joint[j].get(k), s) for _, k, s in keys] for j in r["joints"]]
    parts.append(_table(["joint"] + [html.unescape(h) for h, _, _ in keys], rows))

    parts.append("<h2>Range of motion</h2>")
    rows = []
    for j in r["all_joints"]:
        pj = per_joint.get(j, {})
        rows.append([j, fmt(pj.get("rom_rad"), ".4f"), fmt(pj.get("rom_min_rad"), ".4f"),
                     fmt(pj.get("rom_max_rad"), ".4f"), fmt(pj.get("velocity_peak_rad_s"), ".3f")])
    parts.append(_table(["joint", "ROM [rad]", "min [rad]", "max [rad]", "peak |qdot| [rad/s]"], rows))

    parts.append("<h2>Robot and patient torque</h2>")
    rows = []
    for j in r["all_joints"]:
        tq: Mapping[str, Any] = r["torques"][j]
        for key, label in (("command", "robot command"), ("applied", "robot applied"),
                           ("patient", "patient (simulated)"), ("patient_estimated", "patient (estimated)")):
            s = tq.get(key)
            if s:
                rows.append([j, label, fmt(s["peak_nm"], ".3f"), fmt(s["rms_nm"], ".3f"),
                             fmt(s["mean_nm"], ".3f"), s["samples"]])
        rows.append([j, "work robot / patient [J]", fmt(tq.get("robot_work_j"), ".3f"),
                     fmt(tq.get("patient_work_j"), ".3f"), "", ""])
    parts.append(_table(["joint", "torque", "peak |tau| [N m]", "rms [N m]", "mean [N m]", "samples"], rows))

    return parts


def _section_forces(r: BagAnalysis, joints: list[str]) -> list[str]:
    """Interaction forces: per WrenchStamped topic and /rehab/interaction."""
    parts: list[str] = []
    parts.append("<h2>Interaction forces</h2>")
    if r["forces"]:
        rows = [[t, f["samples"], fmt(f["force_peak_n"], ".2f"), fmt(f["force_mean_n"], ".2f"),
                 " / ".join(fmt(x, ".2f") for x in f["force_axis_peak_n"]), fmt(f["torque_peak_nm"], ".3f")]
                for t, f in r["forces"].items()]
        parts.append(_table(["sensor", "samples", "peak |F| [N]", "mean |F| [N]", "peak |Fx| / |Fy| / |Fz| [N]",
                             "peak |M| [N m]"], rows))
    inter = r.get("interaction")
    if inter:
        parts.append(_table([INTERACTION, ""], [
            ["measured force peak / mean [N]", f"{fmt(inter['measured_force_peak_n'], '.2f')} / "
                                               f"{fmt(inter['measured_force_mean_n'], '.2f')}"],
            ["static force mean [N]", fmt(inter["static_force_mean_n"], ".2f")],
            ["voluntary force peak / mean [N]", f"{fmt(inter['voluntary_force_peak_n'], '.2f')} / "
                                                f"{fmt(inter['voluntary_force_mean_n'], '.2f')}"],
            ["assist / resist / none", " / ".join(f"{inter['share'][k]:.1%}" for k in ("assist", "resist", "none"))],
        ]))
    if not r["forces"] and not inter:
        parts.append("<p class='small'>No force topics in this bag.</p>")

    return parts


def _section_safety(r: BagAnalysis, joints: list[str]) -> list[str]:
    """Safety counters and events, and the diagnostics by status name."""
    parts: list[str] = []
    parts.append("<h2>Deadline misses and safety events</h2>")
    s = r.get("safety")
    if s:
        parts.append(_table(["messages", "deadline misses", "lockstep timeouts", "rejected commands",
                             "saturated steps", "e-stops", "safe holds"],
                            [[s["messages"], s["deadline_misses"], s["lockstep_timeouts"], s["rejected_commands"],
                              s["saturations"], s["estops"], s["safe_holds"]]]))
        if s["events"]:
            parts.append(_table(["t [s]", "source", "state", "latched", "reason"],
                                [[fmt(e["t_s"], ".3f"), e["source"], e["state"], e["latched"], e["reason"]]
                                 for e in s["events"]]))
    else:
        parts.append("<p class='small'>No /rehab/safety messages in this bag.</p>")
    d = r.get("diagnostics")
    if d and d["messages"]:
        parts.append(_table(["level", "count", "first t [s]", "name", "last message"],
                            [[{0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}.get(x["level"], x["level"]), x["count"],
                              fmt(x["first_s"], ".3f"), x["name"], x["message"]] for x in d["by_name"]]))

    return parts


def _section_segments(r: BagAnalysis, joints: list[str]) -> list[str]:
    """The totals per label of every segment kind."""
    parts: list[str] = []
    parts.append("<h2>Segments</h2>")
    if not r["segments"]:
        parts.append("<p class='small'>No segment labels in this bag.</p>")
    for kind, seg in r["segments"].items():
        parts.append(f"<h3>By {html.escape(SEGMENT_TITLES.get(kind, kind))} "
                     f"<span class='small'>({html.escape(seg['source'])}; {seg['count']} segment(s))</span></h3>")
        rows = []
        for item in seg["by_label"].values():
            for j in joints:
                pj = item["per_joint"].get(j) or {}
                rows.append([item["label"], item["segments"], fmt(item["duration_s"], ".3f"), item["samples"], j,
                             fmt(pj.get("mae_rad"), ".5f"), fmt(pj.get("rms_rad"), ".5f"),
                             fmt(pj.get("mat_nm"), ".2f"), fmt(pj.get("rom_rad"), ".4f")])
        parts.append(_table(["label", "segments", "duration [s]", "samples", "joint", "MAE [rad]", "RMS [rad]",
                             "MAT [N m]", "ROM [rad]"], rows))

    return parts


def _html(rep: Report, series_stride: int, qos: dict[str, str], types: dict[str, str]) -> str:
    r = rep.result
    joints = r["joints"] or r["all_joints"]
    parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>Session report: "
             f"{html.escape(Path(r['bag']).name)}</title><style>{_CSS}</style></head><body>"]
    parts.append(f"<h1>Session report: {html.escape(Path(r['bag']).name)}</h1>")
    overview: list[list[Any]] = [
        ["bag", r["bag"]], ["storage", r.get("storage") or "?"], ["messages", r.get("messages")],
        ["duration [s]", fmt(r["duration_s"], ".3f")], ["samples", r["samples"]],
        ["timeline", r.get("timeline", "")], ["first sample stamp [s]", fmt(r["t0_s"], ".3f")],
        ["torque indices from", r["torque_source"]], ["faults (ERROR on /diagnostics)", faults_text(r["faults"])],
    ]
    overview += [["time of " + ", ".join(topics), source] for source, topics in by_source(r.get("time") or {}).items()]
    parts.append(_table(["", ""], overview))
    if r.get("missing"):
        items = "".join(f"<li>{html.escape(m['figure'])}: needs <code>{html.escape(m['needs'])}</code> "
                        f"({html.escape(m['why'])})</li>" for m in r["missing"])
        parts.append(f"<div class='note'>This bag lacks the topics for:<ul>{items}</ul></div>")
    for note in r.get("notes") or []:
        parts.append(f"<p class='note'>{html.escape(note)}</p>")

    for section in (_section_tracking, _section_forces, _section_safety, _section_segments):
        parts += section(r, joints)
    parts.append("<h2>Plots</h2>")
    if series_stride > 1:
        parts.append(f"<p class='small'>Plots draw every {series_stride}th sample (the indices use all).</p>")
    for name in PLOTS:
        if name in rep.plots:
            parts.append(f"<h3>{name}</h3><img alt='{name}' src='data:image/png;base64,"
                         f"{_png_b64(rep.plots[name])}'>")
        else:
            parts.append(f"<p class='note'>{name}: not drawn: {html.escape(rep.skipped.get(name, ''))}</p>")

    parts.append("<h2>Topics</h2>")
    rows = [[t, types.get(t, ""), n, qos.get(t, "")] for t, n in sorted(r["topics"].items())]
    parts.append(_table(["topic", "type", "messages", "recorded QoS"], rows))
    parts.append("<p class='small'>Generated by <code>rehab report</code>.</p></body></html>")
    return "\n".join(parts)


def write_report(bag: Path | str, out_dir: Path | str | None = None, after_s: float = 9.0,
                 dpi: int = 100) -> Report:
    """Analyse ``bag`` and write the plots and ``report.html`` into ``out_dir``.

    Args:
        out_dir: default ``<bag>.report`` beside the bag.

    Raises:
        AnalysisError: the bag cannot be analysed.
    """
    from rehab_bag.playback import adapted_qos
    from rehab_bag.reader import BagStream

    bag = Path(bag)
    an = run_analysis(bag, after_s, require_reference=False, keep_series=True)
    out = Path(out_dir) if out_dir is not None else bag.parent / (bag.name.removesuffix(bag.suffix) + ".report")
    out.mkdir(parents=True, exist_ok=True)
    rep = Report(html=out / "report.html", result=an.result)
    plt = pyplot()
    joints = an.result["joints"] or an.result["all_joints"]
    for name in PLOTS:
        fig, why = PLOTTERS[name](plt, an, joints) if joints else (None, "the bag names no joint")
        if fig is None:
            rep.skipped[name] = why or ""
            continue
        fig.tight_layout()
        path = out / f"{name}.png"
        fig.savefig(path, dpi=dpi)
        plt.close(fig)
        rep.plots[name] = path
    with BagStream(bag) as stream:
        qos = {t: adapted_qos(i.qos).describe() if i.qos else "" for t, i in stream.topics.items()}
        types = {t: i.msgtype for t, i in stream.topics.items()}
    stride = int(an.series.get("timeline", {}).get("stride", 1))
    buf = io.StringIO()
    buf.write(_html(rep, stride, qos, types))
    rep.html.write_text(buf.getvalue(), encoding="utf-8")
    return rep
