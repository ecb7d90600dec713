"""Session analysis: read a bag in chunks and feed :class:`~rehab_analysis.session_analyzer.SessionAnalyzer`.

:func:`analyze_bag` reads any rosbag2 bag (MCAP or SQLite, recorded by this
stack or by ``ros2 bag record``) in constant memory
(:class:`~rehab_bag.reader.BagStream`) and returns the session's
indices: the foundation's pan2013 / zhang2011 tracking and torque indices
per joint (``/joint_states`` and ``/rehab/reference`` samples paired on
their stamps, e = q − qd; τ what the plant applied — the ``/joint_states``
effort, the command after saturation or the hold torque of a rejected one —
and ``/rehab/command`` only for a bag whose states carry no effort
(``torque_source`` says which); time from the first paired sample), and
beside them range of motion, robot and patient torques, interaction forces,
safety counters and events, diagnostics and per-segment figures
(:mod:`rehab_analysis.session_analyzer`). Figures the bag lacks the topics
for are listed in ``missing`` with the topic they need.

With ``require_reference=True`` (the default, the foundation's contract used
by ``rehab up``) a bag without a usable ``/rehab/reference`` is an
:class:`AnalysisError`; with False (``rehab analyze``) only a bag without
``/joint_states`` is, and the rest is analysed on the state samples.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rehab_analysis.bag_topics import (
    FIGURES,
    ORDER,
    SPECS,
    WRENCH_SPEC,
    feed,
    first_joint_state,
    missing_figures,
)
from rehab_analysis.results import BagAnalysis, ModeRecord, PlanRecord
from rehab_analysis.session_analyzer import SessionAnalyzer, SessionResult
from rehab_analysis.text import faults_text, format_summary
from rehab_bag.reader import BagReadError, BagStream, Session, TopicSpec, load_session
from rehab_contracts.topics import COMMAND, DIAGNOSTICS, JOINT_STATES, REFERENCE, TYPES, WRENCH_TYPE

__all__ = [
    "AnalysisError",
    "SessionAnalysis",
    "analyze_bag",
    "analyze_session",
    "faults_text",
    "format_summary",
    "run_analysis",
]


class AnalysisError(Exception):
    """The bag cannot be analysed (not a bag, empty, topics missing, ...)."""


@dataclass
class SessionAnalysis:
    """What :func:`run_analysis` gives: the result and, on request, signals for plots."""

    result: BagAnalysis
    #: thinned signals (SessionAnalyzer.series); empty without keep_series
    series: dict[str, dict[str, Any]] = field(default_factory=dict)
    #: (start [s], end [s], label) per segment kind
    label_runs: dict[str, list[tuple[float, float, str]]] = field(default_factory=dict)


# ---------------------------------------------------------------------------
def _check_required(path: Path, counts: dict[str, int], types: dict[str, str], message_count: int,
                    require_reference: bool, declared: dict[str, int] | None = None,
                    undecodable: dict[str, str] | None = None) -> None:
    declared = declared or {}
    if message_count == 0:
        listed = sum(declared.values())
        if listed:
            raise AnalysisError(f"bag {path} holds no messages, although its metadata.yaml lists {listed}")
        raise AnalysisError(f"bag {path} is empty: it contains no messages")
    for topic in (JOINT_STATES,):
        if undecodable and topic in undecodable:
            raise AnalysisError(f"bag {path}: {topic} cannot be decoded: {undecodable[topic]}")
    required = [(JOINT_STATES, TYPES[JOINT_STATES])]
    if require_reference:
        required.append((REFERENCE, TYPES[REFERENCE]))
    for topic, msgtype in required:
        if topic not in counts:
            have = ", ".join(sorted(counts)) or "none"
            raise AnalysisError(f"bag {path} has no {topic} topic ({msgtype}); its topics: {have}")
        if types[topic] != msgtype:
            raise AnalysisError(f"bag {path}: topic {topic} has type {types[topic]}, expected {msgtype}")
        if counts[topic] == 0:
            lists = f" (its metadata.yaml lists {declared[topic]})" if declared.get(topic) else ""
            raise AnalysisError(f"bag {path} has a {topic} topic but no messages on it{lists}")


#: what the timeline torque (MAT, MART, 0.1 s MART, the segments' MAT) is taken from, as ``torque_source`` says
TORQUE_SOURCE = {
    "applied": f"{JOINT_STATES} effort (applied)",
    "command": f"{COMMAND} (no effort in {JOINT_STATES})",
    "none": f"none (no effort in {JOINT_STATES}, no {COMMAND})",
}
COMMAND_TORQUE_NOTE = (f"the bag's {JOINT_STATES} messages carry no effort: MAT, MART and the segments' "
                       f"MAT are from {COMMAND}, what the controller asked, not what the plant applied")


def _torque_source(has_effort: bool, has_command: bool) -> str:
    """The key of :data:`TORQUE_SOURCE`: the applied effort whenever the states carry it (the plant's
    /joint_states effort is the torque after saturation, or its hold torque for a rejected command);
    the command only without it."""
    if has_effort:
        return "applied"
    return "command" if has_command else "none"


def _analyze_stream(stream: BagStream, joints: list[str], after_s: float, has_reference: bool,
                    has_command: bool, torque: str, keep_series: bool, chunk_messages: int,
                    specs: dict[str, TopicSpec]) -> SessionAnalyzer:
    an = SessionAnalyzer(joints, after_s=after_s, has_reference=has_reference, has_command=has_command,
                         torque_from="command" if torque == "command" else "applied", keep_series=keep_series)
    for chunk in stream.chunks(specs, chunk_messages):
        for topic in sorted(chunk, key=lambda t: ORDER.get(t, 1)):
            feed(an, topic, chunk[topic])
        an.advance()
    an.finish()
    return an


def run_analysis(path: Path | str, after_s: float = 9.0, *, require_reference: bool = True,
                 keep_series: bool = False, chunk_messages: int = 20000) -> SessionAnalysis:
    """Analyse one bag; see :func:`analyze_bag` for the result.

    Args:
        keep_series: also return thinned signals for plots (``rehab report``).
        chunk_messages: messages decoded at a time (memory does not depend
            on the bag's length, only on this).
    """
    path = Path(path)
    try:
        stream = BagStream(path)
    except BagReadError as exc:
        raise AnalysisError(str(exc)) from exc
    try:
        counts = {t: i.count for t, i in stream.topics.items()}
        types = {t: i.msgtype for t, i in stream.topics.items()}
        _check_required(path, counts, types, stream.message_count, require_reference, stream.declared,
                        stream.undecodable)
        has_reference = counts.get(REFERENCE, 0) > 0 and types.get(REFERENCE) == TYPES[REFERENCE]
        has_command = counts.get(COMMAND, 0) > 0 and types.get(COMMAND) == TYPES[COMMAND]
        joints, has_effort = first_joint_state(stream)
        if not joints:
            raise AnalysisError(f"bag {path}: its first {JOINT_STATES} message names no joint (JointState.name "
                                "is empty): there is nothing per joint to analyse")
        specs = {t: s for t, s in SPECS.items() if t in counts}
        wrenches = [t for t, ty in types.items() if ty == WRENCH_TYPE and counts[t] > 0]
        specs.update({t: WRENCH_SPEC for t in wrenches})
        notes: list[str] = []
        torque = _torque_source(has_effort, has_command)
        an = _analyze_stream(stream, joints, after_s, has_reference, has_command, torque, keep_series,
                             chunk_messages, specs)
        # the reference or the command there but never on the state stamps
        problem_ref, problem_cmd = _pairing_problems(an.result(), path, has_reference, has_command)
        if require_reference and (problem_ref or problem_cmd):
            raise AnalysisError(problem_ref or problem_cmd)
        if problem_ref or problem_cmd:
            notes.extend(p for p in (problem_ref, problem_cmd) if p)
            has_reference = has_reference and problem_ref is None
            has_command = has_command and problem_cmd is None
            torque = _torque_source(has_effort, has_command)
            stream.close()
            stream = BagStream(path)
            an = _analyze_stream(stream, joints, after_s, has_reference, has_command, torque, keep_series,
                                 chunk_messages, specs)
        mismatched = list(stream.mismatched)
        storage = stream.storage
        message_count = stream.message_count
        bag_notes = _reading_notes(stream, specs)
        time = {t: c.source for t, c in sorted(stream.time.items())}
        read = dict(stream.read_counts)
        if stream.read_counts.get(JOINT_STATES, 0) == 0:
            raise AnalysisError(f"bag {path}: no {JOINT_STATES} message could be read, although the bag "
                                f"lists {counts[JOINT_STATES]}")
    except BagReadError as exc:
        raise AnalysisError(str(exc)) from exc
    finally:
        stream.close()

    missing = missing_figures(counts, types, mismatched, bool(wrenches))
    if problem_ref:
        missing.insert(0, {"figure": FIGURES[REFERENCE], "needs": REFERENCE, "why": problem_ref})
    if problem_cmd:
        missing.insert(0, {"figure": FIGURES[COMMAND], "needs": COMMAND, "why": problem_cmd})
    for topic, got, want in mismatched:
        notes.append(f"{topic} has type {got}, expected {want}: not analysed")
    res = an.result()
    if res.pairing.late_messages:
        notes.append(f"{res.pairing.late_messages} /joint_states message(s) came more than 1 s (of stamps) "
                     "after newer ones and were left out")
    if torque == "command":
        notes.append(COMMAND_TORQUE_NOTE)
    notes[:0] = bag_notes
    result = _result(res, path, after_s, counts, has_reference, torque)
    if DIAGNOSTICS not in counts or DIAGNOSTICS in mismatched_topics(mismatched, stream):
        result["faults"] = None  # unknown: nothing reports them
    result["storage"] = storage
    result["messages"] = message_count
    result["missing"] = missing
    result["notes"] = notes
    result["warnings"] = list(bag_notes)
    result["time"] = time
    result["read"] = read
    series = an.series() if keep_series else {}
    return SessionAnalysis(result, series, an.label_runs())


def mismatched_topics(mismatched: list[tuple[str, str, str]], stream: BagStream) -> set[str]:
    """Topics not read: of another type than expected, or not decodable."""
    return {t for t, _, _ in mismatched} | set(stream.undecodable)


def _reading_notes(stream: BagStream, specs: dict[str, TopicSpec]) -> list[str]:
    """What the reading found that the figures depend on: counts that differ from metadata.yaml or from
    what was read, topics skipped as undecodable, the log time used for a topic, time going back."""
    notes = [f"{n} (the figures use what was read)" for n in stream.count_notes()]
    for topic in sorted(specs):
        held = stream.topics[topic].count if topic in stream.topics else 0
        got = stream.read_counts.get(topic, 0)
        if topic in stream.undecodable or any(t == topic for t, _, _ in stream.mismatched):
            continue
        if got != held:
            notes.append(f"{topic}: {got} of the {held} messages the storage holds were read")
    for topic, why in sorted(stream.undecodable.items()):
        notes.append(f"{topic} skipped: {why}")
    for topic, why in sorted(stream.substituted.items()):
        if topic in specs:
            notes.append(f"{topic}: {why}")
    for topic, check in sorted(stream.time.items()):
        if check.log_time:
            notes.append(f"{topic} is timed by its log (receive) time: {check.reason}")
        if problem := check.problems():
            notes.append(problem)
    return notes


def _pairing_problems(res: SessionResult, path: Path, has_reference: bool,
                      has_command: bool) -> tuple[str | None, str | None]:
    """Why the reference or the command, though in the bag, met no state stamp (None: they did)."""
    problem_ref = problem_cmd = None
    if has_reference and res.samples == 0:
        problem_ref = (f"bag {path}: no {REFERENCE} stamp equals a {JOINT_STATES} "
                       "stamp; a reference must carry the stamp of the plant step it is for")
    elif has_reference and not any(res.tracking.samples):
        problem_ref = (f"bag {path}: {REFERENCE} names none of the joints of "
                       f"{JOINT_STATES} ({', '.join(res.joints) or 'none'})")
    if has_command and res.pairing.matched["cmd"] == 0:
        problem_cmd = (f"bag {path}: no {COMMAND} stamp equals a paired state stamp; "
                       "an effort command must carry the stamp of the JointState it answers")
    return problem_ref, problem_cmd


def _result(res: SessionResult, path: Path, after_s: float, counts: dict[str, int], has_reference: bool,
            torque: str) -> BagAnalysis:
    per_joint_all = res.per_joint()
    if has_reference:
        joints = [j for k, j in enumerate(res.joints) if res.tracking.samples[k]]
    else:
        joints = list(res.joints)
    origin = res.origin_ns
    p = res.pairing
    modes: list[ModeRecord] = [{"stamp_ns": m["stamp_ns"], "exercise": m["exercise"], "law": m["law"],
                                "t_s": (m["stamp_ns"] - origin) * 1e-9} for m in res.modes]
    plans: list[PlanRecord] = [{"stamp_ns": q["stamp_ns"], "plan_id": q["plan_id"], "exercise": q["exercise"],
                                "method": q["method"], "repetitions": q["repetitions"],
                                "t_s": (q["stamp_ns"] - origin) * 1e-9} for q in res.plans]
    return {
        "bag": str(path),
        "duration_s": float(res.last_ns - origin) * 1e-9,
        "samples": res.samples,
        "joints": joints,
        "per_joint": {j: per_joint_all[j] for j in joints},
        "after_s": after_s,
        "topics": dict(counts),
        "faults": res.diagnostics.errors,
        "t0_s": float(origin) * 1e-9,
        "torque_source": TORQUE_SOURCE[torque],
        "torque_samples": {j: res.torque.samples[k] for k, j in enumerate(res.joints) if j in joints},
        "timeline": (f"{JOINT_STATES} paired with {REFERENCE} on their stamps" if has_reference
                     else f"every {JOINT_STATES} sample (no reference)"),
        "state_samples": res.state_samples,
        "all_joints": list(res.joints),
        "torques": {j: t.to_dict() for j, t in zip(res.joints, res.torques, strict=True)},
        "forces": dict(res.forces),
        "interaction": res.interaction,
        "pstil": res.pstil,
        "safety": res.safety.to_dict() if res.safety else None,
        "diagnostics": res.diagnostics.to_dict(),
        "segments": {kind: k.to_dict() for kind, k in res.segments.items()},
        "modes": modes,
        "episodes": list(res.episodes),
        "plans": plans,
        "pairing": {"matched": dict(p.matched), "unmatched": dict(p.unmatched),
                    "late_messages": p.late_messages, "duplicate_stamps": p.duplicate_stamps},
    }


def analyze_bag(path: Path | str, after_s: float = 9.0, *, require_reference: bool = True) -> BagAnalysis:
    """Tracking and torque indices (and the rest of the session analysis) of one bag.

    Args:
        path: rosbag2 bag directory (MCAP or SQLite), or an .mcap/.db3 file.
        after_s: start of the ``mae_after_rad`` window, from the first
            timeline sample [s] (zhang2011 checks |e| after t = 9 s).
        require_reference: a bag without usable ``/rehab/reference`` is an
            error (else it is analysed on the state samples and the missing
            figures are listed).

    Returns:
        The foundation's keys ``{"bag", "duration_s" (first to last timeline
        sample), "samples" (timeline samples), "joints", "per_joint": {joint:
        {mae_rad, sae_rad, rms_rad, mae_after_rad, mat_nm, mart_nm_s,
        mart_0p1s_nm_s, ...}}, "after_s", "topics" (message counts), "faults"
        (/diagnostics statuses at level ERROR), "t0_s", "torque_source",
        "torque_samples"}`` and the session analysis: ``per_joint`` also has
        ``rom_min_rad, rom_max_rad, rom_rad, velocity_peak_rad_s,
        robot_torque_rms_nm, patient_torque_peak_nm, patient_torque_rms_nm``;
        ``torques`` (per joint: command, applied, robot_interaction, patient,
        patient_estimated statistics and robot/patient work [J]),
        ``forces`` (per WrenchStamped topic), ``interaction``, ``pstil``,
        ``safety`` (deadline misses, timeouts, saturations, events),
        ``diagnostics``, ``segments`` (per kind — method, repetition, law,
        mode, episode, disturbance, safety — the segments and the totals by
        label), ``modes``, ``plans``, ``episodes`` (the plant's disturbance
        episodes), ``missing`` (figures the bag lacks the topics for),
        ``notes``, ``warnings`` (the notes on the reading itself: message
        counts unlike metadata.yaml's, topics skipped as undecodable, log
        time used, time going back or repeating), ``time`` (per topic read:
        ``header stamp`` or ``log time (why)``), ``read`` (messages decoded
        per topic), ``storage``, ``messages`` (in the storage), ``pairing``.
        ``faults`` is None when the bag has no /diagnostics. An index with
        no data is None.

    Raises:
        AnalysisError: the path is not a readable bag, the bag is empty, it
            has no /joint_states (or none that can be decoded or names a
            joint; or, with ``require_reference``, no paired
            /rehab/reference).
    """
    return run_analysis(path, after_s, require_reference=require_reference).result


def analyze_session(session: Session, after_s: float = 9.0) -> BagAnalysis:
    """The foundation's indices of an already loaded :class:`~rehab_bag.reader.Session`.

    Same analyzer as :func:`analyze_bag`, fed the whole session at once; the
    session holds only states, references, commands and diagnostics.
    """
    counts = dict(session.topics)
    types = dict(session.msgtypes)
    _check_required(session.path, counts, types, session.message_count, True)
    has_command = counts.get(COMMAND, 0) > 0
    torque = _torque_source(bool(np.isfinite(session.effort_applied).any()), has_command)
    an = SessionAnalyzer(session.joint_names, after_s=after_s, has_reference=True, has_command=has_command,
                         torque_from="command" if torque == "command" else "applied")
    an.add_state(session.state_ns, session.q, session.qdot, session.effort_applied)
    an.add_reference(session.ref_ns, session.qd, session.method, np.zeros(session.ref_ns.size),
                     [""] * session.ref_ns.size)
    an.add_command(session.cmd_ns, session.tau, [""] * session.cmd_ns.size)
    an.add_diagnostics([(int(round(s * 1e9)), lvl, name, msg) for s, lvl, name, msg in session.diagnostics])
    an.finish()
    res = an.result()
    problem = next((p for p in _pairing_problems(res, session.path, True, has_command) if p), None)
    if problem:
        raise AnalysisError(problem)
    return _result(res, session.path, after_s, counts, True, torque)


def load_and_analyze(path: Path | str, after_s: float = 9.0) -> BagAnalysis:
    """:func:`load_session` then :func:`analyze_session` (the foundation's in-memory path)."""
    return analyze_session(load_session(path), after_s)
