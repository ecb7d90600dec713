"""rehab analyze BAG: the session analysis of a recorded bag.

Any rosbag2 bag with ``/joint_states`` (MCAP or SQLite, from this stack or
``ros2 bag record``): tracking and torque indices per joint, range of
motion, robot vs patient torque, interaction forces, deadline misses and
safety events, per segment; the figures the bag lacks the topics for are
listed. A bag never closed (the recorder was killed: MCAP without footer)
is analysed as far as its complete chunks go, with one line on stderr
saying so and how to repair it (``rehab bag recover``); the exit code is
then that of the analysis. Exit codes: 0 analysed, 2 not analysable (not a
bag, empty, no /joint_states), 3 with ``--strict`` when figures are missing.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any


def cmd_analyze(args: argparse.Namespace) -> int:
    from rehab_analysis.bag_analysis import AnalysisError, analyze_bag
    from rehab_analysis.text import format_analysis, format_missing
    from rehab_bag.reader import reading_unclosed_bags

    # a bag never closed (recorder killed) is analysed as far as it can be read, and said so
    with reading_unclosed_bags() as unclosed:
        try:
            result = analyze_bag(Path(args.bag), after_s=args.after, require_reference=False)
        except AnalysisError as exc:
            result, error = None, exc
    for bag in unclosed:
        print(f"rehab analyze: {bag.notice()}", file=sys.stderr)
    if result is None:
        print(f"rehab analyze: {error}", file=sys.stderr)
        return 2
    if args.json:
        result["notes"][:0] = [bag.notice() for bag in unclosed]
        print(json.dumps(result))
    else:
        print(format_analysis(result, segments_detail=args.segments))
    if args.strict and result["missing"]:
        if args.json:
            print(format_missing(result), file=sys.stderr)
        return 3
    return 0


def register(sub: Any) -> None:
    s = sub.add_parser("analyze", help="session analysis of a recorded bag (indices, ROM, torques, forces, safety)")
    s.add_argument("bag", help="bag directory (or .mcap/.db3 file)")
    s.add_argument("--json", action="store_true", help="one JSON object on stdout and nothing else")
    s.add_argument("--after", type=float, default=9.0, help="mae_after_rad counts errors after S seconds")
    s.add_argument("--segments", action="store_true", help="list every segment, not only the totals per label")
    s.add_argument("--strict", action="store_true", help="exit 3 when the bag lacks topics for some figures")
    s.set_defaults(func=cmd_analyze)
