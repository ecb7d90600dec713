"""rehab: the command line of the rehabilitation robot stack.

Each subcommand is a module of :mod:`rehab_tools.commands` with a
``register(subparsers)`` function; ``rehab --help`` lists them.
"""
from __future__ import annotations

import argparse
import importlib
import pkgutil

from rehab_tools import commands


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="rehab", description="Rehabilitation robot stack: node sets, sessions, bags.")
    sub = ap.add_subparsers(dest="command", required=True)
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        importlib.import_module(f"{commands.__name__}.{info.name}").register(sub)
    return ap


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    raise SystemExit(main())
