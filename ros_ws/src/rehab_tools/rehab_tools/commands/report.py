"""rehab report BAG [--out DIR]: PNG plots and one self-contained HTML page of a session."""
from __future__ import annotations

import argparse
import sys
from typing import Any


def cmd_report(args: argparse.Namespace) -> int:
    from rehab_analysis.bag_analysis import AnalysisError
    from rehab_analysis.report import write_report

    try:
        rep = write_report(args.bag, args.out, after_s=args.after, dpi=args.dpi)
    except AnalysisError as exc:
        print(f"rehab report: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"rehab report: cannot write the report: {exc}", file=sys.stderr)
        return 2
    for name, path in rep.plots.items():
        print(f"{name:<14} {path}")
    for name, why in rep.skipped.items():
        print(f"{name:<14} not drawn: {why}")
    for note in rep.result.get("warnings") or []:
        print(f"{'note':<14} {note}")
    print(f"{'report':<14} {rep.html}  ({rep.html.stat().st_size / 1024:.0f} KiB, {len(rep.plots)} plots inline)")
    return 0


def register(sub: Any) -> None:
    s = sub.add_parser("report", help="PNG plots and a self-contained HTML report of a recorded session")
    s.add_argument("bag", help="bag directory (or .mcap/.db3 file)")
    s.add_argument("--out", default=None, help="output directory (default <bag>.report beside the bag)")
    s.add_argument("--after", type=float, default=9.0, help="mae_after_rad counts errors after S seconds")
    s.add_argument("--dpi", type=int, default=100, help="resolution of the PNG plots")
    s.set_defaults(func=cmd_report)
