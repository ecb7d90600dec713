"""A stand-in study for the claim-map and batch tests: each run writes a
line to a counter file (so runs are counted across worker processes), its
result is a pure function of the job.

Claim "a below b": a = x + noise(seed) (axis x), b = 2 (shared by every
cell), noise(s) = 0.5 (−1)^s / s. With the default 2 seeds x = 1.0 holds,
3.0 fails, and 1.6 and 2.4 are ties (their mean margins ±0.26 are within
the two seeds' spread 0.265); with 5 seeds 1.6 holds and 2.4 fails."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

STUDY = "fake"
MAP_AXES = {"x": "a's value", "y": "a label only", "counter": "file each run appends to"}
MAP_SEEDS = 2
MAP_TIE_SEEDS = 5


def add_arguments(parser) -> None:
    pass


def run(args) -> int:
    return 0


def map_base(args) -> dict:
    return {"x": 0.0, "y": "p", "counter": os.environ.get("FAKE_STUDY_COUNTER", "")}


def map_jobs(cell: dict, seeds: list[int], extra: list[str]) -> list[tuple]:
    return [("a", float(cell["x"]), s, cell["counter"]) for s in seeds] + [("b", 0.0, 0, cell["counter"])]


def map_run_job(job: tuple) -> dict:
    kind, x, seed, counter = job
    if counter:
        with Path(counter).open("a") as f:
            f.write(f"{job!r}\n")
    noise = 0.0 if kind == "b" else 0.5 * (-1) ** seed / seed
    rng = np.random.default_rng(seed)          # bits that must survive the trip from a worker
    return {"kind": kind, "seed": seed, "value": (x + noise) if kind == "a" else 2.0,
            "draws": rng.standard_normal(4).tolist()}


def map_claims(cell: dict, results: dict, seeds: list[int]) -> dict:
    from rehab_studies.verdicts import seeded_verdict

    b = next(r["value"] for r in results.values() if r["kind"] == "b")
    margins = [(b - r["value"]) / b for r in results.values() if r["kind"] == "a"]
    return {"a below b": seeded_verdict(margins, f"a vs {b}")}
