"""A claim map's table: its typed shape, the summary per claim, the text
table, and the verdicts across the maps shipped under docs/maps."""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Literal, TypedDict

#: a verdict: holds beyond the seeds' spread, a tie within it, or fails
Holds = bool | Literal["tie"]


class Verdict(TypedDict, total=False):
    """One claim in one cell (JSON keys as before; ``seeds`` added)."""

    holds: Holds
    margin: float
    band: float
    what: str
    seeds: int          # how many seeds decided it


class CellResult(TypedDict):
    params: dict[str, Any]
    claims: dict[str, Verdict]
    runs: list[Any]
    seeds: list[int]


class ClaimSummary(TypedDict):
    holds_in: list[dict[str, Any]]
    tie_in: list[dict[str, Any]]
    fails_in: list[dict[str, Any]]
    cells: int
    verdict: str


class Axis(TypedDict):
    name: str
    values: list[Any]


class MapTable(TypedDict, total=False):
    study: str
    axis_names: list[str]
    axes: list[Axis]
    base: dict[str, Any]
    seeds: list[int]
    tie_seeds: int
    overrides: list[str]
    cells: list[CellResult]
    runs: int
    wall_s: float
    batches: list[dict[str, Any]]
    summary: dict[str, ClaimSummary]
    files: dict[str, str]
    file: str


class AcrossMaps(TypedDict):
    holds: int
    cells: int
    maps: list[str]
    verdict: str


def summarise(table: MapTable) -> dict[str, ClaimSummary]:
    """Per claim: holds everywhere / only in some cells (which) / nowhere."""
    claims: dict[str, ClaimSummary] = {}
    for cell in table["cells"]:
        for name, v in cell["claims"].items():
            c = claims.setdefault(name, {"holds_in": [], "tie_in": [], "fails_in": [], "cells": 0, "verdict": ""})
            key = {True: "holds_in", "tie": "tie_in", False: "fails_in"}[v["holds"]]
            c[key].append({k: cell["params"][k] for k in table["axis_names"]})   # type: ignore[literal-required]
    for c in claims.values():
        n = len(c["holds_in"]) + len(c["tie_in"]) + len(c["fails_in"])
        c["cells"] = n
        c["verdict"] = ("holds in every cell" if len(c["holds_in"]) == n else
                        "holds only where the map shows" if c["holds_in"] else "never holds in any cell tried")
    return claims


def verdict_word(v: Any) -> str:
    return "yes" if v is True else "tie" if v == "tie" else "no"


def find_cell(table: MapTable, *values: Any) -> CellResult | None:
    """The cell at these axis values (one per axis, in the axes' order)."""
    names = table["axis_names"]
    for cell in table["cells"]:
        if all(cell["params"][n] == v for n, v in zip(names, values, strict=False)):
            return cell
    return None


def _cell_word(v: Verdict | None) -> str:
    if v is None:
        return "-"
    seeds = v.get("seeds")
    return f"{verdict_word(v['holds'])} {v['margin']:+.1%}" + (f" s{seeds}" if seeds is not None else "")


def format_table(table: MapTable) -> str:
    """Per claim, one grid (rows: the first axis, columns: the second) per
    value of the third axis."""
    names = table["axis_names"]
    L = [f"{table['study']} claim map: {' x '.join(names)}; seeds {table['seeds']}"
         + (f" (ties rerun with {table['tie_seeds']})" if table.get("tie_seeds") else "") + f"; base {table['base']}",
         f"({table['runs']} runs in {table['wall_s']:.0f} s; yes = holds beyond the seeds' spread, tie = within it, "
         "no = fails; margin relative; sN = the seeds that decided it)"]
    rows = table["axes"][0]["values"]
    cols = table["axes"][1]["values"] if len(names) > 1 else [None]
    pages = table["axes"][2]["values"] if len(names) > 2 else [None]
    for name, s in table["summary"].items():
        L += ["", f"{name}: {s['verdict']} ({len(s['holds_in'])}/{s['cells']} cells)"]
        for z in pages:
            if z is not None:
                L.append(f"  {names[2]} = {z}")
            label = names[0] + (" \\ " + names[1] if len(names) > 1 else "")
            L.append(f"  {label:<28}" + "".join(f"{'' if c is None else str(c):>20}" for c in cols))
            for r in rows:
                line = f"  {str(r):<28}"
                for c in cols:
                    cell = find_cell(table, *[x for x in (r, c, z) if x is not None])
                    line += f"{_cell_word(cell['claims'].get(name) if cell else None):>20}"
                L.append(line)
    return "\n".join(L)


def repo_root() -> Path | None:
    """The repository (``REHAB_ROOT``, else the source tree this module is in)."""
    for root in ([Path(os.environ["REHAB_ROOT"])] if os.environ.get("REHAB_ROOT") else []) + \
            [Path(__file__).resolve().parents[4]]:
        if (root / "docs").is_dir():
            return root
    return None


def shipped_maps(study: str) -> list[MapTable]:
    """The claim maps shipped for a study under docs/maps (their JSON tables, each with its ``file``)."""
    root = repo_root()
    if root is None or not (root / "docs" / "maps").is_dir():
        return []
    out: list[MapTable] = []
    for f in sorted((root / "docs" / "maps").rglob("*.json")):
        t = json.loads(f.read_text())
        if t.get("study") == study:
            t["file"] = str(f.relative_to(root))
            out.append(t)
    return out


def map_verdicts(tables: list[MapTable]) -> dict[str, AcrossMaps]:
    """Per claim over every cell of the given maps: holds in every cell tried /
    holds only where the maps show / never holds in any reading tried."""
    out: dict[str, AcrossMaps] = {}
    for t in tables:
        for name, smry in t.get("summary", {}).items():
            c = out.setdefault(name, {"holds": 0, "cells": 0, "maps": [], "verdict": ""})
            c["holds"] += len(smry["holds_in"])
            c["cells"] += smry["cells"]
            c["maps"].append(t.get("file", ""))
    for c in out.values():
        c["verdict"] = ("holds in every cell tried" if c["holds"] == c["cells"] else
                        "holds only where the maps show" if c["holds"] else "never holds in any reading tried")
    return out


def format_map_verdicts(claims: dict[str, Any], verdicts: dict[str, AcrossMaps]) -> list[str]:
    """Report lines: each claim's verdict here and across the shipped maps."""
    lines = []
    for name in claims:
        v = verdicts.get(name)
        lines.append(f"  {name}: " + (f"{v['verdict']} ({v['holds']}/{v['cells']} cells; "
                                      f"{', '.join(sorted(set(v['maps'])))})" if v else "no shipped map"))
    return lines


def json_default(x: Any) -> Any:
    try:
        return float(x)
    except (TypeError, ValueError):
        return str(x)
