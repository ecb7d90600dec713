"""Session analysis: read a bag in chunks and feed :class:`~rehab_analysis.session_analyzer.SessionAnalyzer`.

:func:`analyze_bag` reads any rosbag2 bag (MCAP or SQLite, recorded by this
stack or by ``ros2 bag record``) in constant memory
(:class:`~rehab_bag.reader.BagStream`) and returns the session's
indices: the foundation's pan2013 / zhang2011 tracking and torque indices
per joint (``/joint_states`` and ``/rehab/reference`` samples paired on
their stamps, e = q − qd, τ from ``/rehab/command`` at the same stamps or
``JointState.effort`` without one; time from the first paired sample), and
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

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rehab_analysis.session_analyzer import SessionAnalyzer
from rehab_bag.reader import (
    COMMAND_TOPIC,
    COMMAND_TYPE,
    DIAGNOSTICS_TOPIC,
    DIAGNOSTICS_TYPE,
    JOINT_STATE_TYPE,
    JOINT_STATES_TOPIC,
    REFERENCE_TOPIC,
    REFERENCE_TYPE,
    BagReadError,
    BagStream,
    Session,
    TopicChunk,
    TopicSpec,
    _explain,
    load_session,
)

__all__ = [
    "AnalysisError",
    "SessionAnalysis",
    "analyze_bag",
    "analyze_session",
    "format_summary",
    "run_analysis",
]

#: diagnostic_msgs/DiagnosticStatus.ERROR
DIAG_ERROR = 2

PATIENT_EFFORT_TOPIC = "/rehab/patient/effort"
INTERACTION_TOPIC = "/rehab/interaction"
PSTIL_TOPIC = "/rehab/pstil"
MODE_TOPIC = "/rehab/mode"
PLAN_TOPIC = "/rehab/plan"
SAFETY_TOPIC = "/rehab/safety"
WRENCH_TYPE = "geometry_msgs/msg/WrenchStamped"

_XYZ = ("x", "y", "z")
SPECS: dict[str, TopicSpec] = {
    JOINT_STATES_TOPIC: TopicSpec(JOINT_STATE_TYPE, ("position", "velocity", "effort")),
    REFERENCE_TOPIC: TopicSpec(REFERENCE_TYPE, ("position", "method", "repetition"), strings=("plan_id",)),
    COMMAND_TOPIC: TopicSpec(COMMAND_TYPE, ("effort",), strings=("law",)),
    PATIENT_EFFORT_TOPIC: TopicSpec(JOINT_STATE_TYPE, ("effort",)),
    INTERACTION_TOPIC: TopicSpec(
        "rehab_msgs/msg/InteractionState",
        ("voluntary_torque", "robot_torque", "static_force", "measured_force", "mode")
        + tuple(f"voluntary_force.{a}" for a in _XYZ),
    ),
    PSTIL_TOPIC: TopicSpec("rehab_msgs/msg/PstilState", ("rho_max", "level")),
    MODE_TOPIC: TopicSpec("rehab_msgs/msg/ControlMode", objects=True),
    PLAN_TOPIC: TopicSpec("rehab_msgs/msg/ExercisePlan", objects=True),
    SAFETY_TOPIC: TopicSpec("rehab_msgs/msg/SafetyStatus", objects=True),
    DIAGNOSTICS_TOPIC: TopicSpec(DIAGNOSTICS_TYPE, objects=True),
}
WRENCH_SPEC = TopicSpec(WRENCH_TYPE, tuple(f"wrench.{k}.{a}" for k in ("force", "torque") for a in _XYZ))

#: what each topic gives, for the list of figures a bag lacks
FIGURES: dict[str, str] = {
    REFERENCE_TOPIC: "tracking indices (MAE, SAE, RMS, MAE after), segments by interpolation method and "
                     "repetition, the desired trajectory in the plots",
    COMMAND_TOPIC: "commanded torque and segments by controller law (MAT/MART use JointState.effort instead)",
    PATIENT_EFFORT_TOPIC: "patient torque (the simulated patient's voluntary torque) and patient work",
    INTERACTION_TOPIC: "estimated voluntary torque, measured vs static pressing force, assist/resist share",
    "/rehab/wrench/*": "interaction forces at the force/torque sensors (peak and mean |F|)",
    SAFETY_TOPIC: "deadline misses, lockstep timeouts, saturations, safety events and segments by safety state",
    DIAGNOSTICS_TOPIC: "faults and warnings reported by the nodes",
    PSTIL_TOPIC: "segments by disturbance episode (PSTIL level) and rho over time",
    MODE_TOPIC: "segments by exercise mode",
}


class AnalysisError(Exception):
    """The bag cannot be analysed (not a bag, empty, topics missing, ...)."""


@dataclass
class SessionAnalysis:
    """What :func:`run_analysis` gives: the result dict and, on request, signals for plots."""

    result: dict[str, Any]
    #: thinned signals (SessionAnalyzer.series); empty without keep_series
    series: dict[str, dict[str, Any]] = field(default_factory=dict)
    #: (start [s], end [s], label) per segment kind
    label_runs: dict[str, list[tuple[float, float, str]]] = field(default_factory=dict)


# ---------------------------------------------------------------------------
def _check_required(path: Path, counts: dict[str, int], types: dict[str, str], message_count: int,
                    require_reference: bool) -> None:
    if message_count == 0:
        raise AnalysisError(f"bag {path} is empty: it contains no messages")
    required = [(JOINT_STATES_TOPIC, JOINT_STATE_TYPE)]
    if require_reference:
        required.append((REFERENCE_TOPIC, REFERENCE_TYPE))
    for topic, msgtype in required:
        if topic not in counts:
            have = ", ".join(sorted(counts)) or "none"
            raise AnalysisError(f"bag {path} has no {topic} topic ({msgtype}); its topics: {have}")
        if types[topic] != msgtype:
            raise AnalysisError(f"bag {path}: topic {topic} has type {types[topic]}, expected {msgtype}")
        if counts[topic] == 0:
            raise AnalysisError(f"bag {path} has a {topic} topic but no messages on it")


def _missing(counts: dict[str, int], types: dict[str, str], mismatched: list[tuple[str, str, str]],
             has_wrench: bool) -> list[dict[str, str]]:
    out = []
    bad = {t: (got, want) for t, got, want in mismatched}
    for topic, figure in FIGURES.items():
        if topic == "/rehab/wrench/*":
            if not has_wrench:
                out.append({"figure": figure, "needs": f"{topic} ({WRENCH_TYPE})",
                            "why": "no WrenchStamped topic with messages in the bag"})
            continue
        want = SPECS[topic].msgtype
        if topic in bad:
            why = f"{topic} has type {bad[topic][0]}, expected {want}"
        elif topic not in counts:
            why = "not in the bag"
        elif types.get(topic) != want:
            why = f"{topic} has type {types[topic]}, expected {want}"
        elif counts[topic] == 0:
            why = "the topic has no messages"
        else:
            continue
        out.append({"figure": figure, "needs": f"{topic} ({want})", "why": why})
    return out


def _first_joint_names(stream: BagStream) -> list[str]:
    """Names of the first /joint_states message."""
    messages = stream.decoded([JOINT_STATES_TOPIC])
    try:
        for _, _, msg in messages:
            return list(msg.name)
    except Exception as exc:  # noqa: BLE001 - a corrupt file fails here first
        raise BagReadError(f"{stream.path}: cannot read {JOINT_STATES_TOPIC}: {_explain(exc)}") from exc
    finally:
        messages.close()
    return []


#: the plant's report of the disturbance episodes it applies (rehab_hw_sim plant_node)
EPISODES_STATUS_SUFFIX = ": disturbance episodes"


def _episodes(values: Any) -> list[dict[str, Any]]:
    """``episode<i>.<key>`` key/values of the plant's episodes status as one dict per episode."""
    kv = {v.key: v.value for v in values}
    out = []
    for i in range(int(float(kv.get("episodes", 0) or 0))):
        prefix = f"episode{i}."
        ep: dict[str, Any] = {}
        for k, v in kv.items():
            if k.startswith(prefix):
                try:
                    ep[k[len(prefix):]] = float(v)
                except ValueError:
                    ep[k[len(prefix):]] = v
        if {"kind", "start_s", "duration_s"} <= set(ep):
            out.append(ep)
    return out


def _level(level: Any) -> int:
    return level[0] if isinstance(level, (bytes, bytearray)) else int(level)


def _stamp_ns(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _feed(an: SessionAnalyzer, topic: str, ch: TopicChunk) -> None:
    """Hand one topic's chunk to the analyzer."""
    J = an.joints
    if topic == JOINT_STATES_TOPIC:
        an.add_state(ch.stamps_ns(), ch.columns("position", J), ch.columns("velocity", J),
                     ch.columns("effort", J))
    elif topic == REFERENCE_TOPIC:
        an.add_reference(ch.stamps_ns(), ch.columns("position", J), ch.scalars("method", np.int64),
                         ch.scalars("repetition", np.int64), ch.strings("plan_id"))
    elif topic == COMMAND_TOPIC:
        an.add_command(ch.stamps_ns(), ch.columns("effort", J), ch.strings("law"))
    elif topic == PATIENT_EFFORT_TOPIC:
        an.add_patient(ch.stamps_ns(), ch.columns("effort", J))
    elif topic == INTERACTION_TOPIC:
        vf = np.column_stack([ch.scalars(f"voluntary_force.{a}") for a in _XYZ])
        an.add_interaction(ch.stamps_ns(), ch.columns("voluntary_torque", J),
                           ch.columns("robot_torque", J), vf, ch.scalars("static_force"),
                           ch.scalars("measured_force"), ch.scalars("mode", np.int64))
    elif topic == PSTIL_TOPIC:
        an.add_pstil(ch.stamps_ns(), ch.scalars("rho_max"), ch.scalars("level", np.int64))
    elif topic == MODE_TOPIC:
        for m in ch.messages:
            an.add_mode(_stamp_ns(m.header.stamp), m.exercise, m.law)
    elif topic == PLAN_TOPIC:
        for m in ch.messages:
            an.add_plan(_stamp_ns(m.header.stamp), m.plan_id, m.exercise, m.method, m.repetitions)
    elif topic == SAFETY_TOPIC:
        for m in ch.messages:
            counters = {k: int(getattr(m, k)) for k in
                        ("deadline_misses", "lockstep_timeouts", "rejected_commands", "saturations")}
            an.add_safety(_stamp_ns(m.header.stamp), m.source, int(m.state), m.reason, bool(m.latched),
                          counters, list(m.saturated_joints))
    elif topic == DIAGNOSTICS_TOPIC:
        items = []
        for m in ch.messages:
            ns = _stamp_ns(m.header.stamp)
            items.extend((ns, _level(s.level), s.name, s.message) for s in m.status)
            for s in m.status:
                if s.name.endswith(EPISODES_STATUS_SUFFIX):
                    an.add_episodes(_episodes(s.values))
        an.add_diagnostics(items)
    elif ch.spec.msgtype == WRENCH_TYPE:
        f = np.column_stack([ch.scalars(f"wrench.force.{a}") for a in _XYZ])
        m = np.column_stack([ch.scalars(f"wrench.torque.{a}") for a in _XYZ])
        an.add_wrench(topic, ch.stamps_ns(), f, m)


#: order within a chunk: the states first, so that their stamps lead
_ORDER = {JOINT_STATES_TOPIC: 0}


def _analyze_stream(stream: BagStream, joints: list[str], after_s: float, has_reference: bool,
                    has_command: bool, keep_series: bool, chunk_messages: int,
                    specs: dict[str, TopicSpec]) -> SessionAnalyzer:
    an = SessionAnalyzer(joints, after_s=after_s, has_reference=has_reference, has_command=has_command,
                         keep_series=keep_series)
    for chunk in stream.chunks(specs, chunk_messages):
        for topic in sorted(chunk, key=lambda t: _ORDER.get(t, 1)):
            _feed(an, topic, chunk[topic])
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
        _check_required(path, counts, types, stream.message_count, require_reference)
        has_reference = counts.get(REFERENCE_TOPIC, 0) > 0 and types.get(REFERENCE_TOPIC) == REFERENCE_TYPE
        has_command = counts.get(COMMAND_TOPIC, 0) > 0 and types.get(COMMAND_TOPIC) == COMMAND_TYPE
        joints = _first_joint_names(stream)
        specs = {t: s for t, s in SPECS.items() if t in counts}
        wrenches = [t for t, ty in types.items() if ty == WRENCH_TYPE and counts[t] > 0]
        specs.update({t: WRENCH_SPEC for t in wrenches})
        notes: list[str] = []
        an = _analyze_stream(stream, joints, after_s, has_reference, has_command, keep_series,
                             chunk_messages, specs)
        # the reference or the command there but never on the state stamps
        problem_ref = problem_cmd = None
        if has_reference and an.samples == 0:
            problem_ref = (f"bag {path}: no {REFERENCE_TOPIC} stamp equals a {JOINT_STATES_TOPIC} "
                           "stamp; a reference must carry the stamp of the plant step it is for")
        elif has_reference and not any(s.n for s in an.err):
            problem_ref = (f"bag {path}: {REFERENCE_TOPIC} names none of the joints of "
                           f"{JOINT_STATES_TOPIC} ({', '.join(joints) or 'none'})")
        if has_command and an.matched["cmd"] == 0:
            problem_cmd = (f"bag {path}: no {COMMAND_TOPIC} stamp equals a paired state stamp; "
                           "an effort command must carry the stamp of the JointState it answers")
        if require_reference and (problem_ref or problem_cmd):
            raise AnalysisError(problem_ref or problem_cmd)
        if problem_ref or problem_cmd:
            notes.extend(p for p in (problem_ref, problem_cmd) if p)
            has_reference = has_reference and problem_ref is None
            has_command = has_command and problem_cmd is None
            stream.close()
            stream = BagStream(path)
            an = _analyze_stream(stream, joints, after_s, has_reference, has_command, keep_series,
                                 chunk_messages, specs)
        mismatched = list(stream.mismatched)
        storage = stream.storage
        message_count = stream.message_count
    except BagReadError as exc:
        raise AnalysisError(str(exc)) from exc
    finally:
        stream.close()

    missing = _missing(counts, types, mismatched, bool(wrenches))
    if problem_ref:
        missing.insert(0, {"figure": FIGURES[REFERENCE_TOPIC], "needs": REFERENCE_TOPIC, "why": problem_ref})
    if problem_cmd:
        missing.insert(0, {"figure": FIGURES[COMMAND_TOPIC], "needs": COMMAND_TOPIC, "why": problem_cmd})
    for topic, got, want in mismatched:
        notes.append(f"{topic} has type {got}, expected {want}: not analysed")
    if an.late_messages:
        notes.append(f"{an.late_messages} /joint_states message(s) came more than 1 s (of stamps) after "
                     "newer ones and were left out")
    result = _result(an, path, after_s, counts, has_reference, has_command)
    result.update({"storage": storage, "messages": message_count, "missing": missing, "notes": notes})
    series = an.series() if keep_series else {}
    return SessionAnalysis(result, series, an.label_runs())


def _result(an: SessionAnalyzer, path: Path, after_s: float, counts: dict[str, int], has_reference: bool,
            has_command: bool) -> dict[str, Any]:
    per_joint_all = an.per_joint()
    if has_reference:
        joints = [j for k, j in enumerate(an.joints) if an.err[k].n]
    else:
        joints = list(an.joints)
    origin = an.origin_ns if an.origin_ns is not None else (an.first_state_ns or 0)
    last = an.last_timeline_ns if an.last_timeline_ns is not None else origin
    return {
        "bag": str(path),
        "duration_s": float(last - origin) * 1e-9,
        "samples": an.samples,
        "joints": joints,
        "per_joint": {j: per_joint_all[j] for j in joints},
        "after_s": after_s,
        "topics": dict(counts),
        "faults": an.faults,
        "t0_s": float(origin) * 1e-9,
        "torque_source": COMMAND_TOPIC if has_command else f"{JOINT_STATES_TOPIC} effort",
        "torque_samples": {j: an.tau[k].n for k, j in enumerate(an.joints) if j in joints},
        "timeline": (f"{JOINT_STATES_TOPIC} paired with {REFERENCE_TOPIC} on their stamps" if has_reference
                     else f"every {JOINT_STATES_TOPIC} sample (no reference)"),
        "state_samples": an.state_samples,
        "all_joints": list(an.joints),
        "torques": an.torques(),
        "forces": an.forces(),
        "interaction": an.interaction(),
        "pstil": an.pstil(),
        "safety": an.safety(origin),
        "diagnostics": an.diagnostics(origin),
        "segments": an.segments(origin),
        "modes": [dict(m, t_s=(m["stamp_ns"] - origin) * 1e-9) for m in an.modes],
        "episodes": list(an.episodes),
        "plans": [dict(p, t_s=(p["stamp_ns"] - origin) * 1e-9) for p in an.plans],
        "pairing": {"matched": dict(an.matched), "unmatched": dict(an.unmatched),
                    "late_messages": an.late_messages, "duplicate_stamps": an.duplicate_stamps},
    }


def analyze_bag(path: Path | str, after_s: float = 9.0, *, require_reference: bool = True) -> dict[str, Any]:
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
        ``notes``, ``storage``, ``messages``, ``pairing``. An index with no
        data is None.

    Raises:
        AnalysisError: the path is not a readable bag, the bag is empty, it
            has no /joint_states (or, with ``require_reference``, no paired
            /rehab/reference).
    """
    return run_analysis(path, after_s, require_reference=require_reference).result


def analyze_session(session: Session, after_s: float = 9.0) -> dict[str, Any]:
    """The foundation's indices of an already loaded :class:`~rehab_bag.reader.Session`.

    Same analyzer as :func:`analyze_bag`, fed the whole session at once; the
    session holds only states, references, commands and diagnostics.
    """
    counts = dict(session.topics)
    types = dict(session.msgtypes)
    _check_required(session.path, counts, types, session.message_count, True)
    has_command = counts.get(COMMAND_TOPIC, 0) > 0
    an = SessionAnalyzer(session.joint_names, after_s=after_s, has_reference=True, has_command=has_command)
    an.add_state(session.state_ns, session.q, session.qdot, session.effort_applied)
    an.add_reference(session.ref_ns, session.qd, session.method, np.zeros(session.ref_ns.size),
                     [""] * session.ref_ns.size)
    an.add_command(session.cmd_ns, session.tau, [""] * session.cmd_ns.size)
    an.add_diagnostics([(int(round(s * 1e9)), lvl, name, msg) for s, lvl, name, msg in session.diagnostics])
    an.finish()
    if an.samples == 0:
        raise AnalysisError(
            f"bag {session.path}: no {REFERENCE_TOPIC} stamp equals a {JOINT_STATES_TOPIC} "
            "stamp; a reference must carry the stamp of the plant step it is for")
    if not any(s.n for s in an.err):
        raise AnalysisError(
            f"bag {session.path}: {REFERENCE_TOPIC} names none of the joints of "
            f"{JOINT_STATES_TOPIC} ({', '.join(session.joint_names) or 'none'})")
    if has_command and an.matched["cmd"] == 0:
        raise AnalysisError(
            f"bag {session.path}: no {COMMAND_TOPIC} stamp equals a paired state stamp; "
            "an effort command must carry the stamp of the JointState it answers")
    return _result(an, session.path, after_s, counts, True, has_command)


def load_and_analyze(path: Path | str, after_s: float = 9.0) -> dict[str, Any]:
    """:func:`load_session` then :func:`analyze_session` (the foundation's in-memory path)."""
    return analyze_session(load_session(path), after_s)


# ---------------------------------------------------------------------------
def _fmt(value: float | None, spec: str) -> str:
    return "-" if value is None or (isinstance(value, float) and math.isnan(value)) else format(value, spec)


def format_summary(result: dict[str, Any]) -> str:
    """A small table of :func:`analyze_bag`'s result, one row per joint."""
    head = (
        f"{result['bag']}: {result['samples']} samples, {result['duration_s']:.3f} s, "
        f"faults {result['faults']}, torque from {result.get('torque_source', '?')}"
    )
    cols = [
        ("joint", None, ""),
        ("MAE [rad]", "mae_rad", ".5f"),
        ("SAE [rad]", "sae_rad", ".4f"),
        ("RMS [rad]", "rms_rad", ".5f"),
        (f"MAE t>={result['after_s']:g}s", "mae_after_rad", ".5f"),
        ("MAT [Nm]", "mat_nm", ".3f"),
        ("MART [Nm/s]", "mart_nm_s", ".1f"),
        ("MART0.1s [Nm/s]", "mart_0p1s_nm_s", ".2f"),
    ]
    rows = [[c[0] for c in cols]]
    for name in result["joints"]:
        idx = result["per_joint"][name]
        rows.append([name] + [_fmt(idx[key], spec) for _, key, spec in cols[1:]])
    widths = [max(len(r[k]) for r in rows) for k in range(len(cols))]
    lines = [head]
    for i, r in enumerate(rows):
        cells = [r[0].ljust(widths[0])] + [c.rjust(w) for c, w in zip(r[1:], widths[1:], strict=False)]
        lines.append("  ".join(cells))
        if i == 0:
            lines.append("  ".join("-" * w for w in widths))
    return "\n".join(lines)
