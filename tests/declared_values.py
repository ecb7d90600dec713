"""Values a parameter's declaration refuses or takes, derived from the
declaration itself (rehab_contracts.params.Param): the generated tests of
every declared parameter share them."""
from __future__ import annotations

import math

from rehab_contracts.params import Param


def is_int(p: Param) -> bool:
    return isinstance(p.default, int) and not isinstance(p.default, bool)


def scalar_default(p: Param) -> float:
    """The default as one number (a list's first value)."""
    return float(p.default[0]) if isinstance(p.default, list) else float(p.default)


def refused_numbers(p: Param) -> list[float]:
    """Numbers the declaration refuses: NaN, ±inf, beyond either end of its
    range, a fraction for an integer."""
    out = [math.nan, math.inf, -math.inf]
    if p.max is not None:
        out.append(p.max * 10 + 1.0 if p.max > 0 else p.max + 1.0)
    if p.min is not None:
        out.append(p.min * 10 - 1.0 if p.min < 0 else p.min - 1.0)
    if is_int(p):
        out.append(scalar_default(p) + 0.5)
    return out


def refused_values(p: Param) -> list[tuple[str, object]]:
    """(what, value) the declaration refuses, of the parameter's shape: the
    refused numbers and values of the wrong type; for a list, each as one
    bad element beside a good one."""
    out: list[tuple[str, object]] = [(repr(v), v) for v in refused_numbers(p)]
    out += [("a string", "16"), ("a bool", True)]
    if isinstance(p.default, list):
        return [(what, [scalar_default(p), v]) for what, v in out]
    return out


def accepted_value(p: Param) -> object:
    """An in-range value of the parameter other than its default."""
    d = scalar_default(p)
    lo, hi = p.min, p.max
    v = 0.5 * d if d != 0 else lo + 0.25 * (hi - lo)
    assert lo <= v <= hi and v != d, (p.name, v)
    if isinstance(p.default, list):
        return [0.5 * float(x) if x != 0 else v for x in p.default]
    return int(v) if is_int(p) else v
