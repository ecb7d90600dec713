"""pan2013's report: the tables measured beside the paper's, the claims,
the graph check, and the recording rate the paper's Table 2 implies."""
from __future__ import annotations

from typing import Any

import numpy as np

from rehab_studies.repro.pan2013.config import LABELS, PAPER_TABLE2, SEGMENTS


def implied_rates(by_job: dict, methods: list[str], seeds: list[int]) -> dict[str, dict[str, float]]:
    """The recording rate at which the paper's SAE would follow from its MAE if
    its error had our runs' shape: rate = SAE_paper / (MAE_paper × (mean|e| /
    max|e|)_ours × segment duration) — the samples the paper summed, per
    second (reading: 1 kHz control, every sample)."""
    out: dict[str, dict[str, float]] = {}
    for m in methods:
        if m not in PAPER_TABLE2:
            continue
        out[m] = {}
        for seg in SEGMENTS:
            parts = [("small", "undisturbed"), ("large", "undisturbed")] if seg == "undisturbed" else \
                [(seg, "disturbed")]
            shapes, durations = [], []
            for s in seeds:
                rows = [by_job[(m, sess, s)]["summary"][part] for sess, part in parts]
                n = sum(r["samples"] for r in rows)
                mae = max(r["mae"] for r in rows)
                shapes.append(sum(r["sae"] for r in rows) / max(n * mae, 1e-300))
                durations.append(n * 1e-3)
            mae_p, sae_p = PAPER_TABLE2[m][seg]
            out[m][seg] = sae_p / (mae_p * float(np.mean(shapes)) * float(np.mean(durations)))
    return out


def _v(x: Any, f: str) -> str:
    return "-" if x is None else format(x, f)


def format_report(r: dict[str, Any]) -> str:
    rd = r.get("reading", {})
    L = [f"pan2013 — WAM joint 3, +-0.45 rad, 18.1 s, PID (Kp 300, Ki 0.5, Kd 1.5) + position-based impedance; "
         f"seeds {r['seeds'][0]}..{r['seeds'][-1]} averaged (in-process), calibration seed {r['calibration_seed']}",
         f"reading '{rd.get('reading')}': " + ", ".join(f"{k} {v}" for k, v in rd.items() if k != "reading"),
         "", "Table 2 — position tracking [rad]: measured (mean over seeds) | paper"]
    head = f"{'method':<13}" + "".join(f"{seg + ' MAE':>17}{seg + ' SAE':>17}" for seg in SEGMENTS)
    L.append(head)
    for m in r["table2"]:
        row = f"{LABELS.get(m, m):<13}"
        prow = f"{'  paper':<13}"
        for seg in SEGMENTS:
            v = r["table2"][m][seg]
            row += f"{v['mae_rad']:>17.5f}{v['sae_rad']:>17.3f}"
            p = r["paper"]["table2"].get(m, {}).get(seg)
            prow += f"{_v(p and p['mae_rad'], '17.5f')}{_v(p and p['sae_rad'], '17.3f')}"
        L += [row, prow]
    L += ["", "Table 3 — control torque: measured | paper",
          f"{'method':<13}{'MAT [Nm]':>12}{'MART [Nm/s]':>14}{'0.1s MART':>12}   "
          f"{'paper MAT':>10}{'MART':>9}{'0.1s MART':>11}"]
    for m, v in r["table3"].items():
        p = r["paper"]["table3"].get(m, {})
        L.append(f"{LABELS.get(m, m):<13}{v['mat_nm']:>12.3f}{v['mart_nm_s']:>14.1f}{v['mart_0p1s_nm_s']:>12.2f}   "
                 f"{_v(p.get('mat_nm'), '10.3f')}{_v(p.get('mart_nm_s'), '9.2f')}{_v(p.get('mart_0p1s_nm_s'), '11.2f')}")
    if r["method_share"]:
        L += ["", "Dynamic strategy: share of each method per segment (mean over seeds)"]
        for seg, d in r["method_share"].items():
            L.append(f"  {seg:<12} " + "  ".join(f"{k} {v:6.1%}" for k, v in d.items()))
    alt = next((k for k in r if k.startswith("table2_sae_")), None)
    if alt:
        L += ["", f"SAE summed at {alt[len('table2_sae_'):]} instead (same runs) | paper:"]
        for m, d in r[alt].items():
            L.append(f"{LABELS.get(m, m):<13}" + "".join(f"{seg} {d[seg]:>9.3f} ({PAPER_TABLE2[m][seg][1]:.3f})   "
                                                        for seg in SEGMENTS if m in PAPER_TABLE2))
    if r.get("implied_recording_rate_hz"):
        L += ["", "Recording rate the paper's Table 2 implies (its SAE / (its MAE x our mean|e|/max|e| x the "
              "segment's duration)) [Hz]:"]
        for m, d in r["implied_recording_rate_hz"].items():
            L.append(f"  {LABELS.get(m, m):<13}" + "  ".join(f"{seg} {v:7.0f}" for seg, v in d.items()))
    L += ["", f"Claims under reading '{r['reading']['reading']}' (docs/papers.md; tie = difference within the "
          "seeds' spread; margin relative, +- the spread), and across the shipped claim maps (docs/maps):"]
    for name, v in r["claims"].items():
        m = r["claim_margins"].get(name, {})
        across = r.get("maps", {}).get(name)
        L.append(f"  {('TIE' if v == 'tie' else 'YES' if v else 'NO'):<4} {name:<45} margin "
                 f"{m.get('margin', float('nan')):+8.1%} +- {m.get('band', float('nan')):.1%}"
                 + (f"   maps: {across['verdict']} ({across['holds']}/{across['cells']} cells)" if across else ""))
    if r["graph_check"]:
        L += ["", f"Graph runs (seed {r['graph_seed']}, lockstep, recorded) vs in-process:"]
        for k, c in r["graph_check"].items():
            if "max_abs_q_rad" in c:
                L.append(f"  {k:<22} {'agree' if c['agree'] else 'DIFFER'}: max|dq| {c['max_abs_q_rad']:.2e} rad, "
                         f"max|dqd| {c['max_abs_qd_rad']:.2e}, max|dtau| {c['max_abs_tau_nm']:.2e} N m, "
                         f"methods {'equal' if c['methods_equal'] else 'differ'}")
            else:
                L.append(f"  {k:<22} FAILED: {'; '.join(c.get('problems', []))}")
    rt = r["runtime_s"]
    L += ["", f"Fig. 8: {r['figure']}", f"bags: {r['out_dir']}",
          f"runtime: {rt['total']:.0f} s (in-process {rt['in_process']:.0f} s, graph {rt['graph']:.0f} s)"]
    return "\n".join(L)
