"""rehab repro STUDY [--json] [--set NAME=VALUE ...] [--seeds N] [--map PARAM=LIST ...]
[--workers N | --scheduler ADDRESS]: reproduce a paper's experiment (the
studies of the ``rehab_studies`` package) and report its claims, or map them
over parameters the paper does not fix (``rehab_studies.claim_map``); the
runs go to Dask (an embedded cluster unless ``--scheduler``).

The studies are research, not tooling: ``rehab_studies`` uses this package's
runners, and this command imports it only when the CLI is built."""
from __future__ import annotations

import sys


def _dispatch(mod):
    def run(args) -> int:
        if getattr(args, "map", None):
            from rehab_studies.claim_map import run_map

            return run_map(mod, args)
        return mod.run(args)
    return run


def _unavailable(args) -> int:
    print("rehab repro: the rehab_studies package is not installed (scripts/bootstrap builds it)", file=sys.stderr)
    return 2


def register(sub) -> None:
    try:
        from rehab_studies import repro
        from rehab_studies.batch import add_batch_arguments
        from rehab_studies.claim_map import add_map_arguments
    except ImportError:
        s = sub.add_parser("repro", help="reproduce a paper's experiment (needs the rehab_studies package)")
        s.set_defaults(func=_unavailable)
        return
    s = sub.add_parser("repro", help="reproduce a paper's experiment and evaluate its claims "
                       f"({', '.join(sorted(repro.STUDIES)) or 'no studies'})")
    studies = s.add_subparsers(dest="study", required=True, metavar="STUDY")
    for study in sorted(repro.MODULES):
        mod = repro.MODULES[study]
        doc = (mod.__doc__ or "").strip().splitlines()
        p = studies.add_parser(study, help=doc[0] if doc else study, description=(mod.__doc__ or "").strip())
        p.add_argument("--json", action="store_true",
                       help="one JSON object on stdout (progress on stderr, with a JSON line per finished cell)")
        p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                       help="override a node parameter in every run (NODE.NAME=VALUE for one node); repeatable")
        p.add_argument("--seeds", type=int, default=None, metavar="N",
                       help="number of seeds per case (the study's default when not given)")
        add_batch_arguments(p)
        if callable(getattr(mod, "map_jobs", None)):
            add_map_arguments(p, mod)
        mod.add_arguments(p)
        p.set_defaults(func=_dispatch(mod))
