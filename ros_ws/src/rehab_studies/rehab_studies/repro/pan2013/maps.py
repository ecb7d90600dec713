"""pan2013's claim-map hooks (``rehab repro pan2013 --map``,
:mod:`rehab_studies.claim_map`): a cell is a reading, its jobs the eight
sessions per seed, its claims judged as the study judges them."""
from __future__ import annotations

from typing import Any

from rehab_studies.repro.pan2013.claims import claim_verdicts, combine
from rehab_studies.repro.pan2013.config import experiment
from rehab_studies.repro.pan2013.readings import DEFAULT, PARAMS, canonical, check, error_keys, reading, run_key
from rehab_studies.repro.pan2013.runs import run_job

MAP_SEEDS = 2
#: a cell with a tie after MAP_SEEDS runs again with this many seeds
MAP_TIE_SEEDS = 5
MAP_NODE_PARAMS = True
MAP_AXES = {k: h for k, (_, h) in PARAMS.items()}


def map_base(args) -> dict[str, Any]:
    return reading(getattr(args, "reading", None) or DEFAULT, getattr(args, "with_", None) or [])


def _split(cell: dict[str, Any]) -> tuple[dict[str, Any], list[str]]:
    """A cell's reading and its node-parameter overrides (axes named NODE.NAME)."""
    r = {k: v for k, v in cell.items() if k in PARAMS or k == "reading"}
    nodes = [f"{k}={v}" for k, v in cell.items() if k not in r]
    check(r)
    return canonical(r), nodes


def map_jobs(cell: dict[str, Any], seeds: list[int], extra: list[str]) -> list[tuple]:
    cfg = experiment()
    r, nodes = _split(cell)
    return [(m, s, tuple(cfg["sessions"][s]), seed, tuple([*extra, *nodes]), cfg["tail_s"], run_key(r, m))
            for m in cfg["methods"] for s in cfg["sessions"] for seed in seeds]


def map_run_job(job: tuple) -> dict[str, Any]:
    return run_job(job)


def per_seed_of(r: dict[str, Any], results: dict[tuple, dict[str, Any]], methods: list[str],
                seeds: list[int]) -> dict[str, list[dict[str, Any]]]:
    by = {(v["method"], v["session"], v["seed"]): v["summary"] for v in results.values()}
    mae_key, sae_key = error_keys(r)
    return {m: [combine(by[(m, "small", s)], by[(m, "large", s)], mae_key, sae_key) for s in seeds]
            for m in methods}


def map_claims(cell: dict[str, Any], results: dict[tuple, dict[str, Any]], seeds: list[int]) -> dict[str, Any]:
    r, _ = _split(cell)
    verdicts = claim_verdicts(per_seed_of(r, results, experiment()["methods"], seeds))
    return {k: {"holds": v["holds"], "margin": float(v["margin"]), "band": float(v["band"]), "what": v["what"]}
            for k, v in verdicts.items()}
