"""Readings of pan2013 that the paper leaves open, each a named variant of the
reproduction decided by a run (``rehab repro pan2013 --reading NAME``,
``--with PARAM=VALUE``); the claim maps vary them
(:mod:`rehab_studies.repro.pan2013.maps`).

A reading is a dict of the parameters below. Run parameters change the
simulated sessions; evaluation parameters (``sae_rate_hz``, ``error_vs``)
only how Table 2 is read from the same runs.

- ``sweeps``: sweeps of the −0.45 … 0.45 rad range in the 18.1 s session. The
  paper does not say; the joint speed and so every method's tracking error
  scale with it (one sweep ≈ 0.05 rad/s, four ≈ 0.2 rad/s).
- ``pulse``, ``point_rate_hz``: eq. 3's reading
  (:mod:`rehab_control.core.interpolation.pulse_readings`: offset or
  accumulating, per control step or per interpolation point) and n_k's rate
  (0 = the control rate).
- ``pulse_sign_vs``: what eq. 3's sgn(θ_l − θ_a) takes the limb against:
  the bare linear point θ_l (``linear``, the equation as printed), or the
  reference the PID actually tracks, θ_l plus the position-based
  impedance's yield Δq of eq. 4 (``impedance``: sgn(θ_l + Δq − θ_a)). The
  graph's interpolator does not see Δq: in-process only (maps, ``--no-graph``).
- ``damping_ratio``: the arm's damping under the paper's PID, ζ = (K_d + b) /
  (2 √(K_p J)) with J the arm's inertia about J3 and b the plant's viscous
  friction, which this sets (0 = the node set's friction, ζ ≈ 0.09).
- ``disturbance_kind``, ``disturbance_size``: the node set's three episodes
  (``mixed``) or all three windows of one kind (``twitch``, ``tremor``,
  ``push``, each at its node-set size), sizes multiplied by the size factor
  in both sessions (the large session stays 2.5 × the small one).
- ``sae_rate_hz``: SAE summed at the 1 kHz control rate or at a recording
  rate (every 10th sample at 100 Hz); the paper gives none.
- ``error_vs``: Table 2's error against the commanded reference, or
  (``path``) pulse linear's against its linear path without the pulse — the
  interpolation it approximates. The dynamic strategy's error stays against
  its reference in both (its path is not logged).
"""
from __future__ import annotations

import math
from functools import lru_cache
from typing import Any

import numpy as np

from rehab_control.core.interpolation.pulse_readings import CONTROL as PULSE_CONTROL
from rehab_studies.repro.pan2013.config import NODESET
from rehab_studies.repro.pan2013.summary import SAE_RATES_HZ

PARAMS: dict[str, tuple[Any, str]] = {
    "sweeps": (4, "sweeps of the +-0.45 rad range in the session (node set: 4)"),
    "pulse": ("offset_step", "eq. 3: offset_step | offset_point | accumulate_step | accumulate_point"),
    "pulse_sign_vs": ("linear", "eq. 3's sign against: linear (theta_l) | impedance (theta_l + the impedance's "
                                "yield; in-process only)"),
    "point_rate_hz": (0.0, "eq. 3's interpolation points per second (0 = the control rate)"),
    "damping_ratio": (0.0, "the arm's damping ratio under the paper's PID via the plant's viscous friction "
                           "(0 = the node set's, zeta ~ 0.09)"),
    "disturbance_kind": ("mixed", "mixed (node set: twitch, tremor, push) | twitch | tremor | push"),
    "disturbance_size": (1.0, "factor on every disturbance size (both sessions)"),
    "sae_rate_hz": (1000.0, "rate SAE is summed at: 1000 or 100"),
    "error_vs": ("reference", "Table 2's error: reference | path (pulse linear against its linear path)"),
}
#: only change how the same runs are read
EVALUATION = ("sae_rate_hz", "error_vs")
#: change only the runs of the methods that use eq. 3
PULSE_ONLY = ("pulse", "point_rate_hz", "pulse_sign_vs")
SIGN_REFERENCES = ("linear", "impedance")
PULSE_METHODS = ("pulse_linear", "dynamic")
KINDS = ("mixed", "twitch", "tremor", "push")
#: the guard's speed ceiling for held interpolation points [rad/s]: a held point jumps by one point's
#: increment plus the pulse (pehlivan2013 eq. 11's ceiling would refuse the plan otherwise)
POINT_MAX_VELOCITY = 100.0

#: the named readings (``--reading NAME``); "control" is the reproduction as it was before them
#: the reading the evidence favours (docs/pan2013.md, "Readings and claim maps"): one sweep (the paper's
#: Table 2 and 3 ratios between methods), SAE at 100 Hz (its SAE/MAE ratios rule out 1 kHz); eq. 3 as the
#: literal fixed offset per control step (the accumulating readings multiply every error and torque)
DEFAULT = "favoured"
NAMED: dict[str, dict[str, Any]] = {
    "favoured": {"sweeps": 1, "sae_rate_hz": 100.0},
    "control": {},
    "one_sweep": {"sweeps": 1},
    "two_sweeps": {"sweeps": 2},
    "sae_100hz": {"sae_rate_hz": 100.0},
    "pulse_point_100hz": {"pulse": "offset_point", "point_rate_hz": 100.0},
    "pulse_accumulate": {"pulse": "accumulate_step"},
    "pulse_accumulate_point_100hz": {"pulse": "accumulate_point", "point_rate_hz": 100.0},
    "pulse_path_error": {"error_vs": "path"},
    "damped": {"damping_ratio": 0.7},
}


def reading(name: str = DEFAULT, items: list[str] | None = None) -> dict[str, Any]:
    """The reading ``name`` with ``PARAM=VALUE`` items on top, checked."""
    from rehab_studies.claim_map import parse_value

    if name not in NAMED:
        raise ValueError(f"unknown reading '{name}' (known: {', '.join(NAMED)})")
    r = {k: v for k, (v, _) in PARAMS.items()}
    r.update(NAMED[name])
    for item in items or []:
        if "=" not in item:
            raise ValueError(f"--with {item!r}: expected PARAM=VALUE")
        k, v = item.split("=", 1)
        r[k] = parse_value(v)
    check(r)
    r = canonical(r)
    r["reading"] = name
    return r


#: the reading's real-valued parameters: one type each, so that 0 and 0.0 make the same run key
REAL_PARAMS = ("point_rate_hz", "damping_ratio", "disturbance_size", "sae_rate_hz")


def canonical(r: dict[str, Any]) -> dict[str, Any]:
    """r with its real-valued parameters as floats (a checked reading)."""
    return {k: float(v) if k in REAL_PARAMS else v for k, v in r.items()}


def check(r: dict[str, Any]) -> None:
    from rehab_control.core.interpolation.pulse_readings import READINGS
    unknown = [k for k in r if k not in PARAMS and k != "reading"]
    if unknown:
        raise ValueError(f"unknown pan2013 reading parameter(s) {unknown} (known: {', '.join(PARAMS)})")
    if not (isinstance(r["sweeps"], int) and r["sweeps"] >= 1):
        raise ValueError(f"sweeps must be a whole number >= 1, not {r['sweeps']!r}")
    if r["pulse"] not in READINGS:
        raise ValueError(f"pulse must be one of {', '.join(READINGS)}, not {r['pulse']!r}")
    if r["pulse_sign_vs"] not in SIGN_REFERENCES:
        raise ValueError(f"pulse_sign_vs must be one of {', '.join(SIGN_REFERENCES)}, not {r['pulse_sign_vs']!r}")
    if r["disturbance_kind"] not in KINDS:
        raise ValueError(f"disturbance_kind must be one of {', '.join(KINDS)}, not {r['disturbance_kind']!r}")
    for k in ("point_rate_hz", "damping_ratio", "disturbance_size"):
        if not (isinstance(r[k], (int, float)) and math.isfinite(r[k]) and r[k] >= 0):
            raise ValueError(f"{k} must be a number >= 0, not {r[k]!r}")
    if float(r["sae_rate_hz"]) not in (1000.0, *SAE_RATES_HZ):
        raise ValueError(f"sae_rate_hz must be 1000 or one of {SAE_RATES_HZ}, not {r['sae_rate_hz']!r}")
    if r["error_vs"] not in ("reference", "path"):
        raise ValueError(f"error_vs must be reference or path, not {r['error_vs']!r}")


def run_key(r: dict[str, Any], method: str) -> tuple[tuple[str, Any], ...]:
    """The reading's parameters that change one method's runs (hashable)."""
    skip = set(EVALUATION) | {"reading"} | (set() if method in PULSE_METHODS else set(PULSE_ONLY))
    return tuple(sorted((k, v) for k, v in r.items() if k not in skip))


# ---------------------------------------------------------------------------- what a reading changes
@lru_cache(maxsize=4)
def _nodeset_facts() -> dict[str, Any]:
    """What the readings derive from the node set: plant, controller and
    interpolator parameters and the arm's inertia about J3."""
    from rehab_contracts.robot_model import RobotModel
    from rehab_hw_sim.core.robots import resolve_robot_urdf
    from rehab_tools.inprocess import node_parameters
    from rehab_tools.nodeset import load_nodeset

    ns = load_nodeset(NODESET)
    pp = node_parameters(ns, "rehab_hw_sim", "plant")
    cp = node_parameters(ns, "rehab_control", "controller")
    ip = node_parameters(ns, "rehab_control", "interpolator")
    model = RobotModel.from_urdf_string(resolve_robot_urdf(pp["robot"]).read_text())
    return {"plant": pp, "controller": cp, "interpolator": ip, "duration_s": float(ns.duration_s),
            "inertia": float(model.mass_matrix(np.zeros(model.nq))[0, 0])}


def viscous_friction_for(zeta: float) -> float:
    """b such that (K_d + b) / (2 √(K_p J)) = ζ under the node set's PID."""
    f = _nodeset_facts()
    kp, kd = float(f["controller"]["kp"][0]), float(f["controller"]["kv"][0])
    b = 2.0 * zeta * math.sqrt(kp * f["inertia"]) - kd
    if b < 0:
        raise ValueError(f"damping_ratio {zeta:g} is below the PID's own (K_d alone gives "
                         f"{kd / (2 * math.sqrt(kp * f['inertia'])):.3f})")
    return b


def damping_ratio_of(viscous: float) -> float:
    f = _nodeset_facts()
    kp, kd = float(f["controller"]["kp"][0]), float(f["controller"]["kv"][0])
    return (kd + viscous) / (2.0 * math.sqrt(kp * f["inertia"]))


def disturbances_for(kind: str, size: float) -> str:
    """The node set's episodes as ``kind`` (``mixed``: as they are), sizes × size."""
    episodes = [e.split() for e in str(_nodeset_facts()["plant"]["disturbances"]).split(";") if e.strip()]
    size_of = {e[0]: float(e[3]) for e in episodes}
    out = []
    for k, start, dur, sz in episodes:
        kk = k if kind == "mixed" else kind
        base = float(sz) if kind == "mixed" else size_of.get(kind, float(sz))
        out.append(f"{kk} {start} {dur} {base * size:.6g}")
    return "; ".join(out)


def plan_for(sweeps: int) -> tuple[list[float], list[float]]:
    f = _nodeset_facts()
    pos = [float(x) for x in f["interpolator"]["plan_positions"]]
    lo, hi = pos[0], max(pos, key=lambda x: abs(x - pos[0]))
    times = [round(f["duration_s"] * i / sweeps, 6) for i in range(sweeps + 1)]
    return [lo if i % 2 == 0 else hi for i in range(sweeps + 1)], times


def run_overrides(r: dict[str, Any], method: str) -> list[str]:
    """The node-parameter overrides (``--set``) of a reading for one method."""
    out: list[str] = []
    if r["sweeps"] != PARAMS["sweeps"][0]:
        pos, times = plan_for(int(r["sweeps"]))
        out += [f"interpolator.plan_positions={pos}", f"interpolator.plan_times_s={times}"]
    if r["damping_ratio"] > 0:
        out.append(f"plant.viscous_friction={viscous_friction_for(float(r['damping_ratio'])):.6g}")
    if r["disturbance_kind"] != "mixed" or r["disturbance_size"] != 1.0:
        out.append(f"plant.disturbances={disturbances_for(r['disturbance_kind'], float(r['disturbance_size']))}")
    if method in PULSE_METHODS:
        if r["pulse"] != PULSE_CONTROL:
            out.append(f"interpolator.pulse_reading={r['pulse']}")
        if r["point_rate_hz"] > 0:
            out.append(f"interpolator.pulse_points_per_s={float(r['point_rate_hz'])}")
            if r["pulse"].endswith("_point"):
                out.append(f"interpolator.max_velocity=[{POINT_MAX_VELOCITY}]")
    return out



def error_keys(r: dict[str, Any]) -> tuple[str, str]:
    """The summary keys Table 2 is read from under reading r: (MAE, SAE)."""
    suffix = "_path" if r["error_vs"] == "path" else ""
    rate = float(r["sae_rate_hz"])
    sae = f"sae{suffix}" + ("" if rate == 1000.0 else f"_{rate:g}hz")
    return f"mae{suffix}", sae


