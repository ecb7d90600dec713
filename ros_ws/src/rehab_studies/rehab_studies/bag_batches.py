"""Many bags analysed as one batch on Dask (:mod:`rehab_studies.batch`): a
clinic's sessions in parallel, each bag by the one-bag analysis of
``rehab_analysis`` (the same code as ``rehab analyze`` and ``rehab
compare`` serially). Bags are not cached: a bag's path is not its content."""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rehab_studies.batch import Batches


@dataclass
class BagAnalysis:
    """One bag: its analysis, or why it could not be analysed."""

    bag: str
    result: dict[str, Any] | None
    error: str | None


def analyze_one(job: tuple[str, float]) -> BagAnalysis:
    """``rehab analyze``'s analysis of one bag (a worker's job)."""
    from rehab_analysis.bag_analysis import AnalysisError, analyze_bag

    bag, after_s = job
    try:
        return BagAnalysis(bag, analyze_bag(Path(bag), after_s=after_s, require_reference=False), None)
    except AnalysisError as exc:
        return BagAnalysis(bag, None, str(exc))


def analyze_bags(bags: Sequence[Path | str], after_s: float, batches: Batches) -> list[BagAnalysis]:
    """Every bag's analysis, in the bags' order."""
    jobs = [(str(b), float(after_s)) for b in bags]
    return batches.map(analyze_one, jobs, "analyze", cache=False, unit="bags",
                       on_result=lambda i, r: {"bag": r.bag, "ok": r.error is None})


def compare_one(job: tuple[str, float, str]):
    """``rehab compare``'s rows of one bag (a worker's job)."""
    from rehab_analysis.compare import compare_bags

    bag, after_s, label = job
    return compare_bags([bag], after_s=after_s, labels=[label])


def compare_bags_batched(bags: Sequence[Path | str], after_s: float, labels: Sequence[str] | None,
                         batches: Batches):
    """:func:`rehab_analysis.compare.compare_bags` with the bags analysed as one
    batch: the same rows in the same order (each bag by compare_bags itself)."""
    from rehab_analysis.compare import Comparison

    names = list(labels) if labels else [Path(b).name for b in bags]
    jobs = [(str(b), float(after_s), n) for b, n in zip(bags, names, strict=False)]
    parts = batches.map(compare_one, jobs, "compare", cache=False, unit="bags",
                        on_result=lambda i, c: {"bag": jobs[i][0], "ok": not c.errors})
    out = Comparison(after_s=after_s)
    for part in parts:
        out.rows.extend(part.rows)
        out.errors.update(part.errors)
        out.warnings.update(part.warnings)
    return out
