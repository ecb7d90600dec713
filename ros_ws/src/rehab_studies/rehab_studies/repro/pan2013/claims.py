"""pan2013's claims (docs/papers.md) judged over seeds: one seed's Table 2/3
values from its two sessions, the comparisons with the seeds' spread as the
tie band, and the means over seeds."""
from __future__ import annotations

from typing import Any, TypedDict

import numpy as np

from rehab_studies.map_table import Holds
from rehab_studies.repro.pan2013.config import BY_FAR, METHOD_CODES, SEGMENTS
from rehab_studies.repro.pan2013.summary import SessionSummary


class Comparison(TypedDict):
    """a against b over seeds (:func:`compare_margin`)."""

    holds: Holds
    margin: float
    band: float


class ClaimVerdict(TypedDict):
    """One claim: the deciding comparison's verdict, margin and band, what it
    compared, every comparison's verdict, and the claim's own figures."""

    holds: Holds
    margin: float
    band: float
    what: str
    comparisons: dict[str, Holds]
    extra: dict[str, Any]


class SeedValues(TypedDict):
    """One seed's Table 2 (per segment MAE/SAE), Table 3 and method shares of a method."""

    table2: dict[str, dict[str, float]]
    table3: dict[str, float]
    share: dict[str, dict[str, float]]


class Aggregate(TypedDict):
    table2: dict[str, dict[str, dict[str, float]]]
    table3: dict[str, dict[str, float]]
    spread: dict[str, Any]
    method_share: dict[str, dict[str, float]]


PerSeed = dict[str, list[SeedValues]]


def combine(small: SessionSummary, large: SessionSummary, mae_key: str = "mae", sae_key: str = "sae") -> SeedValues:
    """One seed's Table 2/3 values of a method from its two sessions (``mae_key``/
    ``sae_key``: which of the summary's error variants fills Table 2)."""
    und = {"mae": max(small["undisturbed"][mae_key], large["undisturbed"][mae_key]),
           "sae": small["undisturbed"][sae_key] + large["undisturbed"][sae_key]}
    t2 = {"undisturbed": und,
          "small": {"mae": small["disturbed"][mae_key], "sae": small["disturbed"][sae_key]},
          "large": {"mae": large["disturbed"][mae_key], "sae": large["disturbed"][sae_key]}}
    t3 = {k: max(small["torque"][k], large["torque"][k]) for k in ("mat", "mart", "mart01")}
    counts = {"undisturbed": add_counts(small["undisturbed"]["methods"], large["undisturbed"]["methods"]),
              "small": small["disturbed"]["methods"], "large": large["disturbed"]["methods"]}
    share = {seg: {name: c.get(code, 0) / max(1, sum(c.values())) for name, code in METHOD_CODES.items()}
             for seg, c in counts.items()}
    return {"table2": t2, "table3": t3, "share": share}


def add_counts(a: dict[int, int], b: dict[int, int]) -> dict[int, int]:
    return {k: a.get(k, 0) + b.get(k, 0) for k in set(a) | set(b)}


def mean_std(values: list[float]) -> tuple[float, float]:
    a = np.asarray(values, dtype=float)
    return float(a.mean()), float(a.std(ddof=1)) if a.size > 1 else 0.0


def compare_margin(a: list[float], b: list[float], smaller_is_better: bool = True,
                   scale: float | None = None) -> Comparison:
    """a against b over seeds: ``holds`` True if a beats b beyond the seeds'
    spread (the larger of the two standard deviations), "tie" within it, False
    otherwise; ``margin`` = the difference in a's favour and ``band`` = the
    spread, both divided by ``scale`` (default |mean of b|)."""
    (ma, sa), (mb, sb) = mean_std(a), mean_std(b)
    spread = max(sa, sb)
    diff = (mb - ma) if smaller_is_better else (ma - mb)
    holds: Holds = "tie" if abs(diff) <= spread else bool(diff > 0)
    den = scale if scale is not None else (abs(mb) if abs(mb) > 1e-300 else 1.0)
    return {"holds": holds, "margin": diff / den, "band": spread / den}


def compare(a: list[float], b: list[float], smaller_is_better: bool = True) -> Holds:
    """True if a beats b beyond the seeds' spread, "tie" within it, False otherwise."""
    return compare_margin(a, b, smaller_is_better)["holds"]


def all_of(results: list[Holds]) -> Holds:
    if any(r is False for r in results):
        return False
    if any(r == "tie" for r in results):
        return "tie"
    return True


def all_of_margins(comps: dict[str, Comparison]) -> dict[str, Any]:
    """Every comparison must hold; the margin and band of the deciding one: a
    failing comparison before a tie before one that holds, and among equals
    the one furthest below its line (margin − band)."""
    rank = {False: 0, "tie": 1, True: 2}
    worst = min(comps, key=lambda k: (rank[comps[k]["holds"]], comps[k]["margin"] - comps[k]["band"]))
    return {"holds": all_of([c["holds"] for c in comps.values()]), "margin": comps[worst]["margin"],
            "band": comps[worst]["band"], "what": worst}


def evaluate_claims(per_seed: PerSeed) -> tuple[dict[str, Holds], dict[str, Any]]:
    """The claims of docs/papers.md, each true/false/"tie", and what they compared
    (each claim's detail has its ``margin`` and ``band``, :func:`compare_margin`)."""
    verdicts = claim_verdicts(per_seed)
    claims = {k: v["holds"] for k, v in verdicts.items()}
    detail = {k: {**v["comparisons"], "margin": v["margin"], "band": v["band"], "what": v["what"],
                  **v.get("extra", {})} for k, v in verdicts.items()}
    return claims, detail


def claim_verdicts(per_seed: PerSeed) -> dict[str, ClaimVerdict]:
    """Each claim: ``holds``, ``margin``, ``band``, ``what`` (the deciding
    comparison) and ``comparisons`` (every comparison's verdict)."""
    def t2(method, seg, idx):
        return [s["table2"][seg][idx] for s in per_seed[method]]

    def t3(method, idx):
        return [s["table3"][idx] for s in per_seed[method]]

    def claim(comps: dict[str, dict[str, Any]], **extra) -> dict[str, Any]:
        v = all_of_margins(comps)
        return {**v, "comparisons": {k: c["holds"] for k, c in comps.items()}, "extra": extra}

    others = [m for m in per_seed if m != "pulse_linear"]
    out: dict[str, dict[str, Any]] = {}
    if "pulse_linear" in per_seed and others:
        out["pulse_linear_tracks_best"] = claim(
            {f"{seg} {idx} vs {o}": compare_margin(t2("pulse_linear", seg, idx), t2(o, seg, idx))
             for seg in SEGMENTS for idx in ("mae", "sae") for o in others})
        comps = {f"mart vs {o}": compare_margin(t3("pulse_linear", "mart"), t3(o, "mart"), smaller_is_better=False)
                 for o in others}
        ratio = mean_std(t3("pulse_linear", "mart"))[0] / max(mean_std(t3(o, "mart"))[0] for o in others)
        v = claim(comps, ratio_to_next=ratio, by_far_means=BY_FAR)
        if v["holds"] is True and ratio < BY_FAR:
            v["holds"] = False
        v["margin"], v["what"] = ratio / BY_FAR - 1.0, f"MART ratio to the next method / {BY_FAR:g}"
        out["pulse_linear_by_far_worst_mart"] = v
    if "dynamic" in per_seed and "lspb" in per_seed:
        out["dynamic_beats_lspb_tracking_disturbed"] = claim(
            {f"{seg} {idx}": compare_margin(t2("dynamic", seg, idx), t2("lspb", seg, idx))
             for seg in ("small", "large") for idx in ("mae", "sae")})
        for idx, name in (("mat", "mat"), ("mart", "mart"), ("mart01", "mart_0p1s")):
            out[f"dynamic_beats_lspb_{name}"] = claim({idx: compare_margin(t3("dynamic", idx), t3("lspb", idx))})
        dyn = per_seed["dynamic"]
        large = [s["share"]["large"]["pulse_linear"] for s in dyn]
        small = [s["share"]["small"]["pulse_linear"] for s in dyn]
        out["dynamic_picks_pulse_linear_more_under_large"] = claim(
            {"pulse-linear share, large vs small": compare_margin(large, small, smaller_is_better=False, scale=1.0)},
            large=mean_std(large), small=mean_std(small))
    return out


def aggregate(per_seed: PerSeed) -> Aggregate:
    table2, table3, spread2, spread3 = {}, {}, {}, {}
    for method, seeds in per_seed.items():
        table2[method], spread2[method] = {}, {}
        for seg in SEGMENTS:
            mae, sae = mean_std([s["table2"][seg]["mae"] for s in seeds]), \
                mean_std([s["table2"][seg]["sae"] for s in seeds])
            table2[method][seg] = {"mae_rad": mae[0], "sae_rad": sae[0]}
            spread2[method][seg] = {"mae_rad": mae[1], "sae_rad": sae[1]}
        vals = {k: mean_std([s["table3"][k] for s in seeds]) for k in ("mat", "mart", "mart01")}
        table3[method] = {"mat_nm": vals["mat"][0], "mart_nm_s": vals["mart"][0], "mart_0p1s_nm_s": vals["mart01"][0]}
        spread3[method] = {"mat_nm": vals["mat"][1], "mart_nm_s": vals["mart"][1],
                           "mart_0p1s_nm_s": vals["mart01"][1]}
    share: dict[str, dict[str, float]] = {}
    if "dynamic" in per_seed:
        for seg in SEGMENTS:
            share[seg] = {m: mean_std([s["share"][seg][m] for s in per_seed["dynamic"]])[0] for m in METHOD_CODES}
    return {"table2": table2, "table3": table3, "spread": {"table2": spread2, "table3": spread3},
            "method_share": share}

