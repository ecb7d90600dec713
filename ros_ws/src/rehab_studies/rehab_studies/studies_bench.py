"""``rehab bench --studies``: how a claim map's cost grows with the work and
the workers, measured.

A pehlivan2013 claim map of N cells (the hand load, N values: every cell's
three runs distinct, nothing shared, the cache off) runs on an embedded Dask
cluster of 1 and then 2 workers (each warmed up first: the workers' imports
are not the map's cost). Printed: wall time, cells/s and runs/s per worker
count, the scaling from 1 to 2 workers, and from those figures the time of
a 1000-cell x 10-seed map on a 64-worker cluster as a calculation: runs /
(runs/s of one worker x 64 x the efficiency measured at 2 workers).
"""
from __future__ import annotations

import json
import time
from typing import Any, TypedDict

from rehab_studies import claim_map as cm
from rehab_studies.batch import Batches, BatchOptions

#: the modules a worker imports for a pehlivan2013 run
WARM_MODULES = ("rehab_studies.repro.pehlivan2013", "rehab_tools.inprocess")
#: the projection's map: cells, seeds, cluster workers
PROJECTION = {"cells": 1000, "seeds": 10, "workers": 64}
SCALING_GOAL = 1.8


class Measured(TypedDict):
    workers: int
    wall_s: float
    cells_per_s: float
    runs_per_s: float


class StudiesBench(TypedDict):
    study: str
    cells: int
    seeds: int
    runs_per_cell: int
    measured: list[Measured]
    scaling_1_to_2: float | None
    scaling_goal: float
    projection: dict[str, Any]
    ok: bool


def loads(cells: int) -> list[float]:
    """N distinct hand loads [kg] between 0.5 and 2 kg."""
    return [round(0.5 + 1.5 * i / max(1, cells - 1), 4) for i in range(cells)]


def measure(workers: int, cells: int, seeds: int) -> tuple[Measured, int]:
    from rehab_studies.repro import pehlivan2013 as study

    grid = cm.cells_of([("load_kg", loads(cells))], study.map_base(None))
    with Batches(BatchOptions(workers=workers, cache_dir=None)) as batches:
        batches.warm_up(WARM_MODULES)
        t0 = time.monotonic()
        _, runs = cm.run_cells(study, grid, [list(range(1, seeds + 1))] * len(grid), [], batches,
                               label=f"bench studies, {workers} worker{'s' if workers != 1 else ''}")
        wall = time.monotonic() - t0
    return {"workers": workers, "wall_s": wall, "cells_per_s": cells / wall, "runs_per_s": runs / wall}, runs


def projection(one: Measured, scaling: float | None, runs_per_cell_seed: int) -> dict[str, Any]:
    """A 1000-cell x 10-seed map on 64 workers, from the measured figures."""
    runs = PROJECTION["cells"] * PROJECTION["seeds"] * runs_per_cell_seed
    efficiency = (scaling or 1.0) / 2.0
    seconds = runs / (one["runs_per_s"] * PROJECTION["workers"] * efficiency)
    return {**PROJECTION, "runs": runs, "runs_per_s_one_worker": one["runs_per_s"], "efficiency": efficiency,
            "seconds": seconds,
            "formula": f"{runs} runs / ({one['runs_per_s']:.3f} runs/s x {PROJECTION['workers']} workers x "
                       f"{efficiency:.2f} efficiency) = {seconds:.0f} s"}


def run_studies_bench(cells: int = 8, seeds: int = 1, json_out: bool = False) -> StudiesBench:
    if cells < 2 or seeds < 1:
        raise ValueError("--cells must be >= 2 and --seeds >= 1")
    measured: list[Measured] = []
    runs = 0
    for w in (1, 2):
        m, runs = measure(w, cells, seeds)
        measured.append(m)
    per_cell = runs // cells
    scaling = measured[1]["cells_per_s"] / measured[0]["cells_per_s"] if measured[0]["cells_per_s"] else None
    report: StudiesBench = {"study": "pehlivan2013", "cells": cells, "seeds": seeds, "runs_per_cell": per_cell,
                            "measured": measured, "scaling_1_to_2": scaling, "scaling_goal": SCALING_GOAL,
                            "projection": projection(measured[0], scaling, per_cell // seeds), "ok": True}
    if json_out:
        print(json.dumps(report))
    else:
        print(format_bench(report))
    return report


def format_bench(r: StudiesBench) -> str:
    L = [f"rehab bench --studies: {r['study']} claim map, {r['cells']} cells x {r['seeds']} seed(s), "
         f"{r['runs_per_cell']} runs per cell, cache off, embedded Dask cluster (warmed up)",
         f"{'workers':>8} {'wall [s]':>10} {'cells/s':>9} {'runs/s':>9}"]
    for m in r["measured"]:
        L.append(f"{m['workers']:>8} {m['wall_s']:>10.1f} {m['cells_per_s']:>9.3f} {m['runs_per_s']:>9.3f}")
    s = r["scaling_1_to_2"]
    L.append(f"scaling 1 -> 2 workers: {s:.2f}x (goal >= {r['scaling_goal']:g}x)" if s else "scaling: -")
    p = r["projection"]
    L.append(f"projection, {p['cells']} cells x {p['seeds']} seeds on {p['workers']} workers: {p['formula']} "
             f"(~{p['seconds'] / 60:.1f} min; assumes the 2-worker efficiency holds at {p['workers']})")
    return "\n".join(L)
