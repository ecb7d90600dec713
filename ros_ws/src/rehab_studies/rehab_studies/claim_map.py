"""``rehab repro STUDY --map PARAM=LIST [PARAM=LIST [PARAM=LIST]]``: a study's
claims over a grid of parameters the paper does not fix.

A study that can be mapped defines, beside ``STUDY``/``add_arguments``/``run``:

- ``MAP_AXES``: ``{name: help}``, the study's own parameters (its readings of
  the paper); with ``MAP_NODE_PARAMS = True`` an axis may also be any node
  parameter ``NODE.NAME`` of the study's node set (applied as ``--set``);
- ``map_base(args) -> dict``: the parameters every cell starts from (the
  reading chosen on the command line), the axes' values then replace them;
- ``map_jobs(cell, seeds, extra) -> list``: the runs one cell needs, each a
  hashable, picklable job; equal jobs of different cells run once;
- ``map_run_job(job)``: one run (a module-level function: it runs on a Dask
  worker);
- ``map_claims(cell, results, seeds) -> {claim: verdict}``: each verdict a
  dict with ``holds`` (True, False or "tie"), ``margin`` and ``band`` (how far
  the compared quantity is past the claim's line, and the seeds' spread, in
  the same relative units: holds when margin > band, a tie within ±band) and
  ``what`` (what was compared);
- ``MAP_SEEDS``: the default number of seeds per run, and ``MAP_TIE_SEEDS``:
  how many seeds a cell with a tie is rerun with (``--tie-seeds``; absent or
  not above ``MAP_SEEDS``: ties stay as they are — a deterministic study).

``seeds`` is an axis of every map (``--map seeds=2,5,10``: the cell's runs use
seeds 1..N). Every verdict says how many seeds decided it. Every run is
in-process, on Dask (:mod:`rehab_studies.batch`: ``--workers``,
``--scheduler``), cached by content. The table (JSON) and the map (PNG) go to
``--map-out`` (default ``bags/maps``).
"""
from __future__ import annotations

import itertools
import json
import sys
import time
from collections import defaultdict
from pathlib import Path
from types import ModuleType
from typing import Any

from rehab_studies.batch import Batches, BatchOptions
from rehab_studies.map_plot import plot_map
from rehab_studies.map_table import CellResult, MapTable, Verdict, format_table, json_default, summarise
from rehab_studies.progress import Progress

MAX_AXES = 3
#: the axis every map has: the number of seeds of the cell's runs
SEEDS_AXIS = "seeds"


class MapError(ValueError):
    """A --map request the study cannot run."""


def parse_value(raw: str) -> Any:
    """A map value: an int, a float, else the text as it is (``on`` stays ``"on"``)."""
    raw = raw.strip()
    for kind in (int, float):
        try:
            return kind(raw)
        except ValueError:
            pass
    return raw


def parse_axes(items: list[str]) -> list[tuple[str, list[Any]]]:
    """``["a=1,2", "b=x,y"]`` -> ``[("a", [1, 2]), ("b", ["x", "y"])]``."""
    axes: list[tuple[str, list[Any]]] = []
    for item in items:
        if "=" not in item:
            raise MapError(f"--map {item!r}: expected PARAM=V1,V2,...")
        name, raw = item.split("=", 1)
        values = [parse_value(v.strip()) for v in raw.split(",") if v.strip()]
        if not name or not values:
            raise MapError(f"--map {item!r}: a name and at least one value are needed")
        if any(name == n for n, _ in axes):
            raise MapError(f"--map {name}: given twice")
        if name == SEEDS_AXIS and not all(isinstance(v, int) and v >= 1 for v in values):
            raise MapError(f"--map {SEEDS_AXIS}: whole numbers >= 1 (the seeds 1..N of a cell)")
        axes.append((name, values))
    if not 1 <= len(axes) <= MAX_AXES:
        raise MapError(f"--map: one to {MAX_AXES} parameters (PARAM=LIST PARAM=LIST ...)")
    return axes


def check_axes(mod: ModuleType, axes: list[tuple[str, list[Any]]]) -> None:
    known = getattr(mod, "MAP_AXES", {})
    for name, _ in axes:
        if name in known or name == SEEDS_AXIS:
            continue
        if "." in name and getattr(mod, "MAP_NODE_PARAMS", False):
            continue
        raise MapError(f"--map {name}: not a parameter of {mod.STUDY} "
                       f"(its map parameters: {', '.join(sorted([*known, SEEDS_AXIS]))}"
                       f"{'; or a node parameter NODE.NAME' if getattr(mod, 'MAP_NODE_PARAMS', False) else ''})")


def cells_of(axes: list[tuple[str, list[Any]]], base: dict[str, Any]) -> list[dict[str, Any]]:
    """Row-major cells (first axis = rows), each the base updated with its values."""
    names = [n for n, _ in axes]
    return [{**base, **dict(zip(names, combo, strict=True))} for combo in itertools.product(*(v for _, v in axes))]


def study_params(cell: dict[str, Any]) -> dict[str, Any]:
    """The cell as the study's hooks see it (without the seeds axis)."""
    return {k: v for k, v in cell.items() if k != SEEDS_AXIS}


def run_cells(mod: ModuleType, cells: list[dict[str, Any]], seeds_of: list[list[int]], extra: list[str],
              batches: Batches, label: str | None = None) -> tuple[list[CellResult], int]:
    """Every cell's claims; the distinct runs of all cells form one batch.

    A cell's claims are judged as soon as its last run is in (its JSON line,
    under ``--json``, then goes out)."""
    label = label or f"map {mod.STUDY}"
    per_cell = [mod.map_jobs(study_params(c), s, extra) for c, s in zip(cells, seeds_of, strict=True)]
    unique = list(dict.fromkeys(j for js in per_cell for j in js))
    index = {j: i for i, j in enumerate(unique)}
    waiting = [{index[j] for j in js} for js in per_cell]
    cells_of_run: dict[int, list[int]] = defaultdict(list)
    for c, js in enumerate(waiting):
        for i in js:
            cells_of_run[i].append(c)
    results: dict[int, Any] = {}
    out: list[CellResult | None] = [None] * len(cells)
    bar = Progress(label, len(cells), "cells", stream=batches.stream, json_lines=batches.options.json_lines,
                   enabled=batches.options.progress)
    batches.log(f"[{label}] {len(cells)} cells, {len(unique)} distinct runs")
    bar.start()

    def judge(c: int) -> None:
        js = per_cell[c]
        claims = mod.map_claims(study_params(cells[c]), {j: results[index[j]] for j in js}, seeds_of[c])
        claims = {k: Verdict(**{**v, "seeds": len(seeds_of[c])}) for k, v in claims.items()}
        out[c] = {"params": cells[c], "claims": claims, "runs": [_plain(results[index[j]]) for j in js],
                  "seeds": list(seeds_of[c])}
        bar.advance(1, {"cell": cells[c], "seeds": len(seeds_of[c]),
                        "claims": {k: v["holds"] for k, v in claims.items()}})

    def on_result(i: int, value: Any) -> None:
        results[i] = value
        for c in cells_of_run[i]:
            waiting[c].discard(i)
            if not waiting[c]:
                judge(c)

    batches.map(mod.map_run_job, unique, label, on_result=on_result, progress=False)
    bar.close()
    return [c for c in out if c is not None], len(unique)


def run_map_cells(mod: ModuleType, cells: list[dict[str, Any]], seeds: list[int], tie_seeds: int,
                  extra: list[str], batches: Batches) -> tuple[list[CellResult], int]:
    """The map's cells, then the cells with a tie again with ``tie_seeds`` seeds
    (their first runs come from the cache or the first round's batch)."""
    seeds_of = [list(range(1, int(c[SEEDS_AXIS]) + 1)) if SEEDS_AXIS in c else list(seeds) for c in cells]
    out, runs = run_cells(mod, cells, seeds_of, extra, batches)
    tied = [k for k, c in enumerate(out) if any(v["holds"] == "tie" for v in c["claims"].values())
            and len(seeds_of[k]) < tie_seeds and SEEDS_AXIS not in cells[k]]
    if tied:
        batches.log(f"[map {mod.STUDY}] {len(tied)} cells with a tie: again with {tie_seeds} seeds")
        again, more = run_cells(mod, [cells[k] for k in tied], [list(range(1, tie_seeds + 1))] * len(tied), extra,
                                batches, label=f"map {mod.STUDY} ties")
        for k, cell in zip(tied, again, strict=True):
            out[k] = cell
        runs += more
    return out, runs


def _plain(x: Any) -> Any:
    """A run's result without arrays (the table keeps every cell's runs, so its
    verdicts can be checked and re-read without running again)."""
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items() if k != "arrays"}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    return x


def map_name(study: str, axes: list[tuple[str, list[Any]]], base: dict[str, Any]) -> str:
    tag = "_x_".join(n.replace(".", "-") for n, _ in axes)
    reading = base.get("reading")
    return f"{study}_{tag}" + (f"_{reading}" if reading and reading != "default" else "")


def add_map_arguments(parser: Any, mod: ModuleType) -> None:
    axes = ", ".join(sorted([*getattr(mod, "MAP_AXES", {}), SEEDS_AXIS]))
    parser.add_argument("--map", nargs="+", default=None, metavar="PARAM=LIST",
                        help=f"map the claims over one to {MAX_AXES} parameters (comma-separated values), "
                             f"in-process: {axes}" + (", or NODE.NAME" if getattr(mod, "MAP_NODE_PARAMS", False)
                                                      else ""))
    parser.add_argument("--map-out", default=None, metavar="DIR",
                        help="directory for the map's JSON table and PNG (default bags/maps)")
    tie = getattr(mod, "MAP_TIE_SEEDS", 0)
    parser.add_argument("--tie-seeds", type=int, default=tie, metavar="N",
                        help=f"rerun a cell with a tie with N seeds (default {tie}; 0 = never)")


def run_map(mod: ModuleType, args: Any) -> int:
    """The ``--map`` entry point of ``rehab repro STUDY``."""
    try:
        axes = parse_axes(args.map)
        check_axes(mod, axes)
        base = mod.map_base(args)
        options = BatchOptions.from_args(args)
    except (MapError, ValueError) as exc:
        print(f"rehab repro {mod.STUDY}: {exc}", file=sys.stderr)
        return 2
    n_seeds = args.seeds if args.seeds is not None else getattr(mod, "MAP_SEEDS", 2)
    if n_seeds < 1:
        print(f"rehab repro {mod.STUDY}: --seeds must be >= 1", file=sys.stderr)
        return 2
    seeds = list(range(1, n_seeds + 1))
    tie_seeds = int(getattr(args, "tie_seeds", getattr(mod, "MAP_TIE_SEEDS", 0)) or 0)
    cells = cells_of(axes, base)
    t0 = time.monotonic()
    with Batches(options) as batches:
        try:
            out, runs = run_map_cells(mod, cells, seeds, tie_seeds, list(args.set), batches)
        except (MapError, ValueError) as exc:
            print(f"rehab repro {mod.STUDY}: {exc}", file=sys.stderr)
            return 2
        history = [s.as_dict() for s in batches.history]
    table: MapTable = {"study": mod.STUDY, "axis_names": [n for n, _ in axes],
                       "axes": [{"name": n, "values": v} for n, v in axes], "base": base, "seeds": seeds,
                       "tie_seeds": tie_seeds, "overrides": list(args.set), "cells": out, "runs": runs,
                       "wall_s": time.monotonic() - t0, "batches": history}
    table["summary"] = summarise(table)
    out_dir = Path(args.map_out) if getattr(args, "map_out", None) else Path.cwd() / "bags" / "maps"
    stem = map_name(mod.STUDY, axes, base)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / f"{stem}.json").write_text(json.dumps(table, indent=1, default=json_default) + "\n")
    plot_map(table, out_dir / f"{stem}.png")
    table["files"] = {"json": str(out_dir / f"{stem}.json"), "png": str(out_dir / f"{stem}.png")}
    if args.json:
        print(json.dumps(table, default=json_default))
    else:
        print(format_table(table))
        print(f"\nmap: {table['files']['png']}\ntable: {table['files']['json']}")
    return 0
