"""pan2013's experiment as the study runs it: the node set, the paper's
Tables 2 and 3, the claims' constants and one case's overrides."""
from __future__ import annotations

import math
from typing import Any

from rehab_contracts.codes import METHOD_CODES as _ALL_CODES

STUDY = "pan2013"
NODESET = "pan2013"
DEFAULT_SEEDS = 5
SEGMENTS = ("undisturbed", "small", "large")
#: the three methods the dynamic strategy switches between (pan2013)
METHOD_CODES = {m: _ALL_CODES[m] for m in ("lspb", "linear", "pulse_linear")}
LABELS = {"linear": "Linear", "pulse_linear": "Pulse linear", "lspb": "LSPB", "dynamic": "Dynamic"}

#: pan2013 Table 2: (MAE, SAE) [rad] per segment
PAPER_TABLE2 = {
    "linear": {"undisturbed": (0.002135, 1.4167), "small": (0.010762, 0.51978), "large": (0.012954, 0.82595)},
    "pulse_linear": {"undisturbed": (0.001592, 1.0318), "small": (0.0062345, 0.28699),
                     "large": (0.0075015, 0.47091)},
    "lspb": {"undisturbed": (0.001805, 1.378), "small": (0.011144, 0.72372), "large": (0.014481, 0.94948)},
    "dynamic": {"undisturbed": (0.0018315, 1.3776), "small": (0.0084096, 0.48574),
                "large": (0.011735, 0.88922)},
}
#: pan2013 Table 3: MAT [N m], MART [N m/s], 0.1 s MART [N m/s]
PAPER_TABLE3 = {"linear": (13.197, 308.75, 164.21), "pulse_linear": (13.608, 831.41, 142.14),
                "lspb": (12.974, 277.32, 122.38), "dynamic": (12.039, 276.84, 107.18)}
#: "by far the worst MART": at least this many times the next method's
BY_FAR = 1.5
#: calibration: the impedance yields at most this much to the strongest interaction [rad] (1 deg)
YIELD_RAD = math.radians(1.0)
#: calibration: the chi scales map this percentile of the large-disturbance raw values to the domain top
CHI_PERCENTILE = 99.0


def experiment() -> dict[str, Any]:
    """The node set's ``pan2013`` block: methods, sessions, tail, calibration seed."""
    import yaml

    from rehab_tools.nodeset import load_nodeset

    ns = load_nodeset(NODESET)
    block = (yaml.safe_load(ns.path.read_text()) or {}).get("pan2013") or {}
    return {"methods": list(block.get("methods", ["linear", "pulse_linear", "lspb", "dynamic"])),
            "sessions": {k: list(v) for k, v in (block.get("sessions") or {
                "small": ["plant.disturbance_scale=1.0"], "large": ["plant.disturbance_scale=2.5"]}).items()},
            "tail_s": float(block.get("segment_tail_s", 0.5)),
            "calibration_seed": int(block.get("calibration_seed", 1000))}


def case_overrides(method: str, session: list[str], seed: int, extra: list[str]) -> list[str]:
    return [f"interpolator.method={method}", *session, f"plant.seed={seed}", *extra]

