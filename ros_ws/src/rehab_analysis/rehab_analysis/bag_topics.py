"""The topics a session analysis reads, and how each topic's chunk feeds the analyzer.

Per topic: its message type and the fields decoded (:data:`SPECS`, for
:class:`~rehab_bag.reader.BagStream`), the figures it gives (:data:`FIGURES`,
for the list of what a bag lacks), and :func:`feed`, which hands a decoded
chunk to :class:`~rehab_analysis.session_analyzer.SessionAnalyzer`.
"""
from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from rehab_analysis.results import MissingFigure
from rehab_analysis.session_analyzer import SessionAnalyzer
from rehab_analysis.streams.safety import COUNTERS
from rehab_bag.reader import BagReadError, BagStream, TopicChunk, TopicSpec
from rehab_bag.source import explain
from rehab_contracts.topics import (
    COMMAND,
    DIAGNOSTICS,
    INTERACTION,
    JOINT_STATES,
    MODE,
    PATIENT_EFFORT,
    PLAN,
    PSTIL,
    REFERENCE,
    SAFETY,
    TYPES,
    WRENCH_PREFIX,
    WRENCH_TYPE,
)

__all__ = ["EPISODES_STATUS_SUFFIX", "FIGURES", "ORDER", "SPECS", "WRENCH_SPEC", "WRENCH_TOPICS", "episodes_of", "feed",
           "first_joint_state", "missing_figures"]

#: every wrench topic, as the list of missing figures names them
WRENCH_TOPICS = WRENCH_PREFIX + "*"

_XYZ = ("x", "y", "z")
SPECS: dict[str, TopicSpec] = {
    JOINT_STATES: TopicSpec(TYPES[JOINT_STATES], ("position", "velocity", "effort")),
    REFERENCE: TopicSpec(TYPES[REFERENCE], ("position", "method", "repetition"), strings=("plan_id",)),
    COMMAND: TopicSpec(TYPES[COMMAND], ("effort",), strings=("law",)),
    PATIENT_EFFORT: TopicSpec(TYPES[PATIENT_EFFORT], ("effort",)),
    INTERACTION: TopicSpec(
        TYPES[INTERACTION],
        ("voluntary_torque", "robot_torque", "static_force", "measured_force", "mode")
        + tuple(f"voluntary_force.{a}" for a in _XYZ),
    ),
    PSTIL: TopicSpec(TYPES[PSTIL], ("rho_max", "level")),
    MODE: TopicSpec(TYPES[MODE], objects=True),
    PLAN: TopicSpec(TYPES[PLAN], objects=True),
    SAFETY: TopicSpec(TYPES[SAFETY], objects=True),
    DIAGNOSTICS: TopicSpec(TYPES[DIAGNOSTICS], objects=True),
}
WRENCH_SPEC = TopicSpec(WRENCH_TYPE, tuple(f"wrench.{k}.{a}" for k in ("force", "torque") for a in _XYZ))

#: what each topic gives, for the list of figures a bag lacks
FIGURES: dict[str, str] = {
    REFERENCE: "tracking indices (MAE, SAE, RMS, MAE after), segments by interpolation method and "
               "repetition, the desired trajectory in the plots",
    COMMAND: "commanded torque and segments by controller law",
    PATIENT_EFFORT: "patient torque (the simulated patient's voluntary torque) and patient work",
    INTERACTION: "estimated voluntary torque, measured vs static pressing force, assist/resist share",
    WRENCH_TOPICS: "interaction forces at the force/torque sensors (peak and mean |F|)",
    SAFETY: "deadline misses, lockstep timeouts, saturations, safety events and segments by safety state",
    DIAGNOSTICS: "faults and warnings reported by the nodes",
    PSTIL: "segments by disturbance episode (PSTIL level) and rho over time",
    MODE: "segments by exercise mode",
}


def missing_figures(counts: dict[str, int], types: dict[str, str], mismatched: list[tuple[str, str, str]],
                    has_wrench: bool) -> list[MissingFigure]:
    """The figures the bag lacks the topics for: figure, needs (topic and type), why."""
    out: list[MissingFigure] = []
    bad = {t: (got, want) for t, got, want in mismatched}
    for topic, figure in FIGURES.items():
        if topic == WRENCH_TOPICS:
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


def first_joint_state(stream: BagStream) -> tuple[list[str], bool]:
    """Names of the first /joint_states message, and whether it carries an effort per joint."""
    messages = stream.decoded([JOINT_STATES])
    try:
        for _, _, msg in messages:
            return list(msg.name), len(msg.effort) > 0 and len(msg.effort) == len(msg.name)
    except Exception as exc:  # noqa: BLE001 - a corrupt file fails here first
        raise BagReadError(f"{stream.path}: cannot read {JOINT_STATES}: {explain(exc)}") from exc
    finally:
        messages.close()
    return [], False


#: the plant's report of the disturbance episodes it applies (rehab_hw_sim plant_node)
EPISODES_STATUS_SUFFIX = ": disturbance episodes"


def episodes_of(values: Any) -> list[dict[str, Any]]:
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


def _states(an: SessionAnalyzer, ch: TopicChunk) -> None:
    J = an.joints
    an.add_state(ch.stamps_ns(), ch.columns("position", J), ch.columns("velocity", J), ch.columns("effort", J))


def _reference(an: SessionAnalyzer, ch: TopicChunk) -> None:
    an.add_reference(ch.stamps_ns(), ch.columns("position", an.joints), ch.scalars("method", np.int64),
                     ch.scalars("repetition", np.int64), ch.strings("plan_id"))


def _command(an: SessionAnalyzer, ch: TopicChunk) -> None:
    an.add_command(ch.stamps_ns(), ch.columns("effort", an.joints), ch.strings("law"))


def _patient(an: SessionAnalyzer, ch: TopicChunk) -> None:
    an.add_patient(ch.stamps_ns(), ch.columns("effort", an.joints))


def _interaction(an: SessionAnalyzer, ch: TopicChunk) -> None:
    J = an.joints
    vf = np.column_stack([ch.scalars(f"voluntary_force.{a}") for a in _XYZ])
    an.add_interaction(ch.stamps_ns(), ch.columns("voluntary_torque", J), ch.columns("robot_torque", J), vf,
                       ch.scalars("static_force"), ch.scalars("measured_force"), ch.scalars("mode", np.int64))


def _pstil(an: SessionAnalyzer, ch: TopicChunk) -> None:
    an.add_pstil(ch.stamps_ns(), ch.scalars("rho_max"), ch.scalars("level", np.int64))


def _modes(an: SessionAnalyzer, ch: TopicChunk) -> None:
    for m in ch.messages:
        an.add_mode(_stamp_ns(m.header.stamp), m.exercise, m.law)


def _plans(an: SessionAnalyzer, ch: TopicChunk) -> None:
    for m in ch.messages:
        an.add_plan(_stamp_ns(m.header.stamp), m.plan_id, m.exercise, m.method, m.repetitions)


def _safety(an: SessionAnalyzer, ch: TopicChunk) -> None:
    for m in ch.messages:
        counters = {k: int(getattr(m, k)) for k in COUNTERS}
        an.add_safety(_stamp_ns(m.header.stamp), m.source, int(m.state), m.reason, bool(m.latched),
                      counters, list(m.saturated_joints))


def _diagnostics(an: SessionAnalyzer, ch: TopicChunk) -> None:
    items: list[tuple[int, int, str, str]] = []
    for m in ch.messages:
        ns = _stamp_ns(m.header.stamp)
        items.extend((ns, _level(s.level), s.name, s.message) for s in m.status)
        for s in m.status:
            if s.name.endswith(EPISODES_STATUS_SUFFIX):
                an.add_episodes(episodes_of(s.values))
    an.add_diagnostics(items)


#: how each topic's chunk is handed to the analyzer (the wrench topics: by type, in :func:`feed`)
_FEEDERS: dict[str, Callable[[SessionAnalyzer, TopicChunk], None]] = {
    JOINT_STATES: _states, REFERENCE: _reference, COMMAND: _command, PATIENT_EFFORT: _patient,
    INTERACTION: _interaction, PSTIL: _pstil, MODE: _modes, PLAN: _plans, SAFETY: _safety,
    DIAGNOSTICS: _diagnostics,
}


def feed(an: SessionAnalyzer, topic: str, ch: TopicChunk) -> None:
    """Hand one topic's chunk to the analyzer."""
    feeder = _FEEDERS.get(topic)
    if feeder is not None:
        feeder(an, ch)
    elif ch.spec.msgtype == WRENCH_TYPE:
        f = np.column_stack([ch.scalars(f"wrench.force.{a}") for a in _XYZ])
        m = np.column_stack([ch.scalars(f"wrench.torque.{a}") for a in _XYZ])
        an.add_wrench(topic, ch.stamps_ns(), f, m)


#: order within a chunk: the states first, so that their stamps lead
ORDER = {JOINT_STATES: 0}
