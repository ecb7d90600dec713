"""rehab segments BAG: pan2013's indices over the whole run and over its
disturbed and undisturbed segments (from the disturbance episodes the plant
recorded), and the interpolation methods in use per segment."""
from __future__ import annotations

import argparse
import json
import sys
from typing import Any


def cmd_segments(args: argparse.Namespace) -> int:
    from rehab_analysis.segment_report import analyze_segments, format_segments

    try:
        r = analyze_segments(args.bag, args.tail)
    except Exception as exc:  # noqa: BLE001 - a bad bag is reported, not a traceback
        print(f"rehab segments: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(r) if args.json else format_segments(r))
    return 0


def register(sub: Any) -> None:
    s = sub.add_parser("segments", help="pan2013 indices per disturbed/undisturbed segment of a bag")
    s.add_argument("bag")
    s.add_argument("--tail", type=float, default=0.5, help="recovery time counted into each disturbed segment [s]")
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=cmd_segments)
