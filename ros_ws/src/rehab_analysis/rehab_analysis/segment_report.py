"""A recorded session's pan2013 indices per segment (``rehab segments BAG``).

The streams come from :func:`rehab_bag.reader.load_session`
(/joint_states, /rehab/reference, /rehab/command, paired on their stamps; the
torque is what the plant applied, as in :mod:`rehab_analysis.bag_analysis`);
the disturbance episodes from the plant's ``plant: disturbance episodes``
status on /diagnostics (key/values ``episode<i>.kind``, ``.start_s``,
``.duration_s``, ``.size_nm``, ...), and the PSTIL from /rehab/pstil, both
read with the project's one streaming reader (rehab_bag.reader.BagStream). The indices are :mod:`rehab_analysis.segments`.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, TypedDict

import numpy as np

from rehab_analysis.bag_analysis import TORQUE_SOURCE
from rehab_analysis.bag_topics import EPISODES_STATUS_SUFFIX, episodes_of
from rehab_analysis.results import SegmentReport
from rehab_analysis.segments import session_segments
from rehab_analysis.streams.pairing import applied_torque
from rehab_contracts.topics import DIAGNOSTICS, PSTIL


class PstilArrays(TypedDict):
    """The /rehab/pstil stream by step: step id, ρ_max, level (pan2013's PSTIL)."""

    step: np.ndarray
    rho_max: np.ndarray
    level: np.ndarray


class SessionArrays(TypedDict):
    """Per plant step that has a state, a reference and a command (see :func:`session_arrays`)."""

    joint_names: list[str]
    t: np.ndarray
    step_ns: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    e: np.ndarray
    tau: np.ndarray
    tau_applied: np.ndarray
    has_effort: bool
    method: np.ndarray
    episodes: list[dict[str, Any]]
    pstil: PstilArrays


def read_extras(bag: Path | str) -> tuple[list[dict[str, Any]], PstilArrays]:
    """(episodes, pstil) of a bag: the plant's last episode report, and the
    PSTIL stream as arrays ``step``, ``rho_max``, ``level`` (empty if none)."""
    from rehab_bag.reader import BagStream

    episodes: list[dict[str, Any]] = []
    steps: list[int] = []
    rho: list[float] = []
    level: list[int] = []
    with BagStream(Path(bag)) as reader:
        for topic, _, msg in reader.decoded([DIAGNOSTICS, PSTIL]):
            if topic == PSTIL:
                steps.append(int(msg.step))
                rho.append(float(msg.rho_max))
                level.append(int(msg.level))
                continue
            for status in msg.status:
                if status.name.endswith(EPISODES_STATUS_SUFFIX):
                    episodes = episodes_of(status.values)
    order = np.argsort(steps, kind="stable")
    pstil: PstilArrays = {"step": np.asarray(steps, dtype=int)[order], "rho_max": np.asarray(rho)[order],
                          "level": np.asarray(level, dtype=int)[order]}
    return episodes, pstil


def session_arrays(bag: Path | str) -> SessionArrays:
    """Per plant step (states with a reference and a command of the same stamp):
    t [s], q, qd, e = q − qd, tau (the command), tau_applied (what the plant
    applied in the step: the effort of the next state; NaN without one),
    method; has_effort (the states carry effort); plus episodes and the PSTIL."""
    from rehab_bag.reader import load_session

    s = load_session(bag)
    state_ns, si = np.unique(s.state_ns, return_index=True)
    _, ri = np.unique(s.ref_ns, return_index=True)
    _, ci = np.unique(s.cmd_ns, return_index=True)
    common = np.intersect1d(np.intersect1d(state_ns, s.ref_ns[ri]), s.cmd_ns[ci])
    if common.size == 0:
        raise ValueError(f"{bag}: no step has a joint state, a reference and a command")
    keys, effort = applied_torque(state_ns, s.effort_applied[si])
    tau_applied = np.full((common.size, len(s.joint_names)), np.nan)
    _, ia, ib = np.intersect1d(common, keys, assume_unique=True, return_indices=True)
    tau_applied[ia] = effort[ib]

    def pick(ns: np.ndarray, idx: np.ndarray) -> np.ndarray:
        return idx[np.searchsorted(ns[idx], common)]

    si, ri, ci = pick(s.state_ns, si), pick(s.ref_ns, ri), pick(s.cmd_ns, ci)
    episodes, pstil = read_extras(bag)
    return {"joint_names": s.joint_names, "t": common * 1e-9, "step_ns": common, "q": s.q[si],
            "qd": s.qd[ri], "e": s.q[si] - s.qd[ri], "tau": s.tau[ci], "tau_applied": tau_applied,
            "has_effort": bool(np.isfinite(s.effort_applied).any()), "method": s.method[ri].astype(int),
            "episodes": episodes, "pstil": pstil}


def analyze_segments(bag: Path | str, tail_s: float = 0.5) -> SegmentReport:
    """pan2013's indices per segment of a bag; the torque is what the plant applied
    (``/rehab/command`` only when the states carry no effort: ``torque_source`` says which)."""
    a = session_arrays(bag)
    torque = "applied" if a["has_effort"] else "command"
    out = session_segments(a["t"], a["e"], a["tau_applied"] if a["has_effort"] else a["tau"], a["method"],
                           a["episodes"], tail_s)
    out["bag"] = str(bag)
    out["joints"] = a["joint_names"]
    out["samples"] = int(a["t"].size)
    out["torque_source"] = TORQUE_SOURCE[torque]
    return out


def format_segments(r: SegmentReport) -> str:
    lines = [f"{r['bag']}: {r['samples']} samples, {len(r['episodes'])} disturbance episode(s), "
             f"tail {r['tail_s']:g} s, torque from {r['torque_source']}"]
    for ep in r["episodes"]:
        lines.append(f"  {ep.get('kind')}: {ep.get('start_s'):g} s + {ep.get('duration_s'):g} s, "
                     f"size {ep.get('size_nm', 0):.3g} N m")
    head = f"{'segment':<12} {'joint':<10} {'MAE [rad]':>10} {'SAE [rad]':>10} {'MAT [Nm]':>9} " \
           f"{'MART [Nm/s]':>12} {'MART0.1s':>9}  methods"
    lines.append(head)

    def fmt(v: float | None, f: str) -> str:
        return "-" if v is None else format(v, f)

    for d, seg in ((r["whole"], "whole"), (r["disturbed"], "disturbed"), (r["undisturbed"], "undisturbed")):
        share = ", ".join(f"{k} {v:.0%}" for k, v in d["method_share"].items())
        for j, name in enumerate(r["joints"]):
            lines.append(f"{seg:<12} {name:<10} {fmt(d['mae_rad'][j], '10.5f')} {fmt(d['sae_rad'][j], '10.4f')} "
                         f"{fmt(d['mat_nm'][j], '9.3f')} {fmt(d['mart_nm_s'][j], '12.1f')} "
                         f"{fmt(d['mart_0p1s_nm_s'][j], '9.2f')}  {share}")
    return "\n".join(lines)
