"""rehab compare BAG...: one table of the indices across sessions.

The bags are analysed as one batch on Dask (``rehab_studies.bag_batches``:
an embedded cluster, ``--scheduler`` for an existing one, ``--workers 0``
serially), the rows in the bags' order whatever finishes first. Without the
``rehab_studies`` package they are analysed one by one here."""
from __future__ import annotations

import argparse
import json
import sys


def cmd_compare(args: argparse.Namespace) -> int:
    from rehab_analysis.compare import comparison_csv, format_comparison

    if args.label and len(args.label) != len(args.bags):
        print(f"rehab compare: {len(args.label)} --label for {len(args.bags)} bags", file=sys.stderr)
        return 2
    try:
        cmp = _compare(args)
    except ValueError as exc:
        print(f"rehab compare: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps({"rows": cmp.rows, "errors": cmp.errors, "warnings": cmp.warnings, "after_s": cmp.after_s}))
    elif args.csv and cmp.rows:
        sys.stdout.write(comparison_csv(cmp))
    elif cmp.rows:
        print(format_comparison(cmp))
    for bag, notes in cmp.warnings.items():
        for note in notes:
            print(f"rehab compare: note: {bag}: {note}", file=sys.stderr)
    for bag, err in cmp.errors.items():
        print(f"rehab compare: not analysed: {err if bag in err else f'{bag}: {err}'}", file=sys.stderr)
    if not cmp.rows:
        return 2
    if cmp.errors and not args.skip_bad:
        print(f"rehab compare: {len(cmp.errors)} of {len(args.bags)} bags skipped (--skip-bad to exit 0 anyway)",
              file=sys.stderr)
        return 1
    return 0


def _compare(args: argparse.Namespace):
    try:
        from rehab_studies.bag_batches import compare_bags_batched
        from rehab_studies.batch import Batches, BatchOptions
    except ImportError:
        from rehab_analysis.compare import compare_bags

        return compare_bags(args.bags, after_s=args.after, labels=args.label)
    with Batches(BatchOptions.from_args(args)) as batches:
        return compare_bags_batched(args.bags, args.after, args.label, batches)


def register(sub) -> None:
    s = sub.add_parser("compare", help="one table of the indices across sessions")
    s.add_argument("bags", nargs="+", help="bag directories (or .mcap/.db3 files)")
    s.add_argument("--label", nargs="+", default=None, help="a name per bag for the table (default: its name)")
    s.add_argument("--after", type=float, default=9.0, help="mae_after_rad counts errors after S seconds")
    s.add_argument("--skip-bad", action="store_true", help="exit 0 when some bags cannot be analysed (still named)")
    s.add_argument("--workers", type=int, default=None, metavar="N",
                   help="Dask worker processes of the embedded cluster (default: the cores); 0 = serial")
    s.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="analyse on an existing Dask cluster (default: $DASK_SCHEDULER_ADDRESS, else embedded)")
    out = s.add_mutually_exclusive_group()
    out.add_argument("--json", action="store_true", help="one JSON object with every row")
    out.add_argument("--csv", action="store_true", help="CSV, one line per bag and joint")
    s.set_defaults(func=cmd_compare)
