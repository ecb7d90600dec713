"""One in-process session of pan2013 (a worker's job): under a reading
(:func:`run_job`) or as the reproduction ran before the readings
(:func:`run_case`)."""
from __future__ import annotations

from typing import Any

import numpy as np

from rehab_studies.repro.pan2013.config import NODESET, case_overrides
from rehab_studies.repro.pan2013.readings import PARAMS, PULSE_METHODS, run_overrides
from rehab_studies.repro.pan2013.summary import session_summary


def run_case(job: tuple[str, str, list[str], int, list[str], float, bool]) -> dict[str, Any]:
    """One in-process session (a worker process): its summary, and its arrays when asked."""
    from rehab_tools.inprocess import run_inprocess
    from rehab_tools.nodeset import load_nodeset

    method, session, session_overrides, seed, extra, tail_s, keep = job
    run = run_inprocess(load_nodeset(NODESET), None, case_overrides(method, session_overrides, seed, extra))
    e = run.q - run.qd
    episodes = run.extras["disturbance_episodes"]
    out = {"method": method, "session": session, "seed": seed,
           "summary": session_summary(run.t, e, run.tau, run.method, episodes, tail_s), "episodes": episodes}
    if keep:
        out["arrays"] = {"t": run.t, "q": run.q, "qd": run.qd, "tau": run.tau, "method": run.method,
                         "rho_max": run.extras.get("rho_max"), "level": run.extras.get("level")}
    return out



def path_error(run, method: str, interp: dict[str, Any]) -> np.ndarray | None:
    """Pulse linear's error against its linear path (None for other methods)."""
    if method != "pulse_linear":
        return None
    from rehab_control.core.interpolation.linear import linear

    times = np.asarray([float(x) for x in interp["plan_times_s"]])
    pos = np.asarray([float(x) for x in interp["plan_positions"]]).reshape(-1, run.q.shape[1])
    q, _, _ = linear(times, pos).evaluate(np.clip(run.t, times[0], times[-1]))
    return run.q - q


def impedance_shaped_position(core, q: np.ndarray) -> np.ndarray:
    """The position eq. 3's sign is taken against when it compares with the
    impedance-shaped reference: sgn(θ_l + Δq − θ_a) = sgn(θ_l − (θ_a − Δq)),
    so the stream is given θ_a − Δq (Δq of eq. 4, the controller's last step)."""
    return np.asarray(q, dtype=float) - core.law.dq


def reading_run(r: dict[str, Any], method: str, session_overrides: list[str], seed: int, extra: list[str],
                duration_s: float | None = None):
    """(node set, in-process run) of one method and session under reading r."""
    from rehab_tools.inprocess import run_inprocess
    from rehab_tools.nodeset import load_nodeset

    ns = load_nodeset(NODESET)
    ns.apply_overrides([*case_overrides(method, list(session_overrides), seed, list(extra)), *run_overrides(r, method)])
    shaped = r["pulse_sign_vs"] == "impedance" and method in PULSE_METHODS
    return ns, run_inprocess(ns, duration_s, None, stream_position=impedance_shaped_position if shaped else None)


def run_job(job: tuple) -> dict[str, Any]:
    """One in-process session of a reading: (method, session, session overrides,
    seed, extra overrides, tail, key[, keep]) -> its summary (``key`` =
    :func:`run_key`; with ``keep`` also its arrays)."""
    from rehab_tools.inprocess import node_parameters

    method, session, session_overrides, seed, extra, tail_s, key = job[:7]
    keep = bool(job[7]) if len(job) > 7 else False
    r = {**{k: v for k, (v, _) in PARAMS.items()}, **dict(key)}
    ns, run = reading_run(r, method, list(session_overrides), seed, list(extra))
    interp = node_parameters(ns, "rehab_control", "interpolator")
    e = run.q - run.qd
    episodes = run.extras["disturbance_episodes"]
    summary = session_summary(run.t, e, run.tau, run.method, episodes, tail_s, path_error(run, method, interp))
    out = {"method": method, "session": session, "seed": seed, "summary": summary, "episodes": episodes,
           "safety_events": len(run.extras.get("safety_events", []))}
    if keep:
        out["arrays"] = {"t": run.t, "q": run.q, "qd": run.qd, "tau": run.tau, "method": run.method,
                         "rho_max": run.extras.get("rho_max"), "level": run.extras.get("level")}
    return out

