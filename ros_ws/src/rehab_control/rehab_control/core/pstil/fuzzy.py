"""Mamdani fuzzy evaluation of the PSTIL, pan2013 §II.B and Table 1.

Two inputs, χp and χv, one output ρ, five sets each: NZ, ZE, PS, PM, PB.
The membership functions are only in the paper's Fig. 1; here they are
triangles spread evenly over each domain with shoulders at the ends (a fair
reading, docs/papers.md): centres at lo + i (hi − lo)/4, i = 0..4, half-width
(hi − lo)/4, NZ = 1 below its centre and PB = 1 above its centre. Domains
(pan2013 §IV.A): χp ∈ [−0.1, 1.0], χv ∈ [−0.2, 1.2], ρ ∈ [0, 1]; inputs are
clipped to their domains.

Inference: each rule (row χv, column χp of Table 1) fires with the minimum
of its two memberships; each output set is clipped at the largest strength
of its rules (min implication, max aggregation); ρ is the centroid of the
union over the output domain, sampled at ``resolution`` points. ρ therefore
lies in [c, 1 − c] with c = 1/12 (the centroid of the half-triangle NZ).
As with any Mamdani centroid of clipped sets, the surface is monotone at the
set centres but may dip slightly between them (by up to 0.014 here, where
two rules of the same output set hand over).
"""
from __future__ import annotations

import numpy as np

SETS = ("NZ", "ZE", "PS", "PM", "PB")

#: pan2013 Table 1: RULES[row χv][column χp] = output set
TABLE1: tuple[tuple[str, ...], ...] = (
    ("NZ", "NZ", "ZE", "ZE", "PS"),   # χv NZ
    ("NZ", "ZE", "PS", "PS", "PM"),   # χv ZE
    ("ZE", "ZE", "PS", "PS", "PM"),   # χv PS
    ("ZE", "PS", "PS", "PM", "PB"),   # χv PM
    ("PS", "PM", "PM", "PB", "PB"),   # χv PB
)


def memberships(x: float | np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Degrees of the five sets at x (clipped to [lo, hi]); shape (..., 5)."""
    x = np.clip(np.asarray(x, dtype=float), lo, hi)
    w = (hi - lo) / 4.0
    centres = lo + w * np.arange(5)
    mu = np.clip(1.0 - np.abs(x[..., None] - centres) / w, 0.0, 1.0)
    mu[..., 0] = np.where(x <= centres[0], 1.0, mu[..., 0])
    mu[..., 4] = np.where(x >= centres[4], 1.0, mu[..., 4])
    return mu


def _memberships5(x: float, lo: float, hi: float) -> list[float]:
    """:func:`memberships` of one value, in plain Python (the per-step path)."""
    x = lo if x < lo else hi if x > hi else x
    w = (hi - lo) / 4.0
    out = [1.0 - abs(x - (lo + w * i)) / w for i in range(5)]
    out = [m if m > 0.0 else 0.0 for m in out]
    if x <= lo:
        out[0] = 1.0
    if x >= lo + 4 * w:
        out[4] = 1.0
    return out


class FuzzyPstil:
    """ρ = centroid of the Mamdani inference of Table 1 at (χp, χv)."""

    def __init__(self, chi_p_domain: tuple[float, float] = (-0.1, 1.0),
                 chi_v_domain: tuple[float, float] = (-0.2, 1.2), rho_domain: tuple[float, float] = (0.0, 1.0),
                 resolution: int = 201, table: tuple[tuple[str, ...], ...] = TABLE1) -> None:
        for name, (lo, hi) in (("chi_p", chi_p_domain), ("chi_v", chi_v_domain), ("rho", rho_domain)):
            if not lo < hi:
                raise ValueError(f"{name} domain must have lo < hi, got ({lo}, {hi})")
        if resolution < 3:
            raise ValueError("resolution must be >= 3")
        self.chi_p_domain = tuple(map(float, chi_p_domain))
        self.chi_v_domain = tuple(map(float, chi_v_domain))
        self.rho_domain = tuple(map(float, rho_domain))
        self.y = np.linspace(*self.rho_domain, int(resolution))
        self.out_mu = memberships(self.y, *self.rho_domain).T          # (5, R)
        idx = {s: i for i, s in enumerate(SETS)}
        self.rule_out = [[idx[s] for s in row] for row in table]   # [χv row][χp column] -> output set

    def strengths(self, chi_p: float, chi_v: float) -> np.ndarray:
        """Aggregated firing strength of each output set, shape (5,)."""
        return np.array(self._strengths(float(chi_p), float(chi_v)))

    def _strengths(self, chi_p: float, chi_v: float) -> list[float]:
        mp = _memberships5(chi_p, *self.chi_p_domain)
        mv = _memberships5(chi_v, *self.chi_v_domain)
        out = [0.0] * 5
        # a rule with a zero membership fires with 0 and changes nothing: only the
        # (at most two) nonzero sets of each input take part
        active_p = [p for p in range(5) if mp[p] > 0.0]
        for v in range(5):
            if mv[v] <= 0.0:
                continue
            row = self.rule_out[v]
            for p in active_p:
                f = mv[v] if mv[v] < mp[p] else mp[p]
                if f > out[row[p]]:
                    out[row[p]] = f
        return out

    def rho(self, chi_p: float, chi_v: float) -> float:
        s = self._strengths(float(chi_p), float(chi_v))
        # max over the sets of min(strength, set); a set of strength 0 adds nothing (memberships >= 0)
        agg = None
        for i in range(5):
            if s[i] > 0.0:
                clipped = np.minimum(self.out_mu[i], s[i])
                agg = clipped if agg is None else np.maximum(agg, clipped, out=agg)
        if agg is None:
            agg = np.zeros_like(self.y)
        total = agg.sum()
        if total <= 0.0:
            return float(0.5 * (self.rho_domain[0] + self.rho_domain[1]))
        return float(agg.dot(self.y) / total)

    def surface(self, chi_p: np.ndarray, chi_v: np.ndarray) -> np.ndarray:
        """ρ over a grid (pan2013 Fig. 2), shape (len(chi_v), len(chi_p))."""
        return np.array([[self.rho(p, v) for p in chi_p] for v in chi_v])
