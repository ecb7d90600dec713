"""A recorded session's loop streams as whole arrays (:func:`load_session`).

:func:`load_session` reads only the topics the tracking analysis needs
(/joint_states, /rehab/reference, /rehab/command, /diagnostics) through
:class:`~rehab_bag.reader.BagStream` and returns a :class:`Session` whose
arrays are sorted by time (header stamps, or log times where the stamps
are not set: :class:`~rehab_bag.time_check.TimeCheck`), with joint columns
in the order of ``/joint_states``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from rosbags.typesys.store import Typestore

from rehab_bag.cdr_columns import NSEC, SEC, columns, decode_topic, scalars, stamps_ns
from rehab_bag.source import BagReadError
from rehab_bag.stream import BagStream
from rehab_bag.time_check import TimeCheck
from rehab_contracts.topics import COMMAND, DIAGNOSTICS, JOINT_STATES, REFERENCE, TYPES

__all__ = ["SESSION_TOPICS", "Session", "load_session"]

#: the topics :func:`load_session` reads, with the types they must have
SESSION_TOPICS: dict[str, str] = {t: TYPES[t] for t in (JOINT_STATES, REFERENCE, COMMAND, DIAGNOSTICS)}


@dataclass
class Session:
    """One recorded session as arrays (SI units: s, rad, rad/s, rad/s², N m).

    Every stream is sorted by its header stamp (stable: equal stamps keep
    their recording order). Joint columns follow :attr:`joint_names`, the
    names of ``/joint_states``; a joint that a message does not list, or an
    empty array in the message, gives NaN. ``*_ns`` are the stamps in
    integer nanoseconds (use them to match streams exactly), ``*_t`` the
    same in seconds.
    """

    path: Path
    joint_names: list[str]
    # /joint_states (sensor_msgs/msg/JointState)
    state_ns: NDArray[np.int64]
    state_t: NDArray[np.float64]
    q: NDArray[np.float64]
    qdot: NDArray[np.float64]
    effort_applied: NDArray[np.float64]
    # /rehab/reference (rehab_msgs/msg/Reference)
    ref_ns: NDArray[np.int64]
    ref_t: NDArray[np.float64]
    ref_step: NDArray[np.uint64]
    qd: NDArray[np.float64]
    qd_dot: NDArray[np.float64]
    qd_ddot: NDArray[np.float64]
    method: NDArray[np.uint8]
    # /rehab/command (rehab_msgs/msg/EffortCommand)
    cmd_ns: NDArray[np.int64]
    cmd_t: NDArray[np.float64]
    cmd_step: NDArray[np.uint64]
    tau: NDArray[np.float64]
    #: message count per topic (all topics of the bag, from its index).
    topics: dict[str, int] = field(default_factory=dict)
    #: message type per topic.
    msgtypes: dict[str, str] = field(default_factory=dict)
    #: (stamp [s], level, status name, status message), one per DiagnosticStatus.
    diagnostics: list[tuple[float, int, str, str]] = field(default_factory=list)
    #: bag start and end (log time) [ns]; 0 for an empty bag.
    start_ns: int = 0
    end_ns: int = 0

    @property
    def message_count(self) -> int:
        """Total messages in the bag."""
        return sum(self.topics.values())



def _timed(topic: str, stamps: NDArray[np.int64], logs: dict[str, list[int]]) -> NDArray[np.int64]:
    """The header stamps, or the log times where :class:`TimeCheck` says the stamps are not set."""
    if stamps.size and TimeCheck.first(topic, stamps).log_time:
        return np.asarray(logs[topic], dtype=np.int64)
    return stamps


def load_session(path: Path | str, typestore: Typestore | None = None) -> Session:
    """Load the streams of one recorded session.

    Reads through :class:`BagStream` (so what it opens, and refuses, is the
    same), holding the four topics' messages in memory at once. Each stream
    is timed as :meth:`BagStream.chunks` times it (:class:`TimeCheck`, on
    all its messages at once).

    Args:
        path: rosbag2 bag directory (MCAP or SQLite storage).
        typestore: types for bags without embedded definitions; defaults to
            :func:`~rehab_bag.typestore.rehab_typestore`.

    Raises:
        BagReadError: ``path`` is not a readable bag, or one of the session
            topics has an unexpected message type.
    """
    path = Path(path)
    with BagStream(path, typestore) as bag:
        topics = {t: i.count for t, i in bag.topics.items()}
        msgtypes = {t: i.msgtype for t, i in bag.topics.items()}
        for conn in bag.reader.connections:
            expected = SESSION_TOPICS.get(conn.topic)
            if expected is not None and conn.msgtype != expected:
                raise BagReadError(
                    f"{path}: topic {conn.topic} has type {conn.msgtype}, expected {expected}"
                )
        if bad := [t for t in SESSION_TOPICS if t in bag.undecodable]:
            raise BagReadError(f"{path}: {bad[0]} cannot be decoded: {bag.undecodable[bad[0]]}")
        raws: dict[str, list[bytes]] = {t: [] for t in SESSION_TOPICS}
        logs: dict[str, list[int]] = {t: [] for t in SESSION_TOPICS}
        for topic, log_ns, raw in bag.messages([t for t in SESSION_TOPICS if t in topics]):
            raws[topic].append(raw)
            logs[topic].append(log_ns)
        rstore = bag.typestore
        start_ns, end_ns = bag.start_ns, bag.end_ns
        diagnostics: list[tuple[float, int, str, str]] = []
        for raw in raws[DIAGNOSTICS]:
            msg: Any = rstore.deserialize_cdr(raw, TYPES[DIAGNOSTICS])
            stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
            for status in msg.status:
                level = status.level
                level = level[0] if isinstance(level, (bytes, bytearray)) else int(level)
                diagnostics.append((stamp, level, status.name, status.message))

    # /joint_states
    js_raws = raws[JOINT_STATES]
    js_fields = (SEC, NSEC, "position", "velocity", "effort")
    js_groups = decode_topic(js_raws, TYPES[JOINT_STATES], rstore, js_fields)
    joint_names: list[str] = []
    for g in sorted(js_groups, key=lambda g: int(g.rows.min())):
        joint_names.extend(x for x in g.names if x not in joint_names)
    n = len(js_raws)
    state_ns = _timed(JOINT_STATES, stamps_ns(js_groups, n), logs)
    order = np.argsort(state_ns, kind="stable")
    state_ns = state_ns[order]
    q = columns(js_groups, n, "position", joint_names)[order]
    qdot = columns(js_groups, n, "velocity", joint_names)[order]
    effort = columns(js_groups, n, "effort", joint_names)[order]

    # /rehab/reference
    ref_raws = raws[REFERENCE]
    ref_fields = (SEC, NSEC, "step", "position", "velocity", "acceleration", "method")
    ref_groups = decode_topic(ref_raws, TYPES[REFERENCE], rstore, ref_fields)
    m = len(ref_raws)
    ref_ns = _timed(REFERENCE, stamps_ns(ref_groups, m), logs)
    rorder = np.argsort(ref_ns, kind="stable")
    ref_ns = ref_ns[rorder]

    # /rehab/command
    cmd_raws = raws[COMMAND]
    cmd_groups = decode_topic(cmd_raws, TYPES[COMMAND], rstore, (SEC, NSEC, "step", "effort"))
    k = len(cmd_raws)
    cmd_ns = _timed(COMMAND, stamps_ns(cmd_groups, k), logs)
    corder = np.argsort(cmd_ns, kind="stable")
    cmd_ns = cmd_ns[corder]

    return Session(
        path=path,
        joint_names=joint_names,
        state_ns=state_ns,
        state_t=np.asarray(state_ns * 1e-9, dtype=np.float64),
        q=q,
        qdot=qdot,
        effort_applied=effort,
        ref_ns=ref_ns,
        ref_t=np.asarray(ref_ns * 1e-9, dtype=np.float64),
        ref_step=scalars(ref_groups, m, "step", np.uint64)[rorder],
        qd=columns(ref_groups, m, "position", joint_names)[rorder],
        qd_dot=columns(ref_groups, m, "velocity", joint_names)[rorder],
        qd_ddot=columns(ref_groups, m, "acceleration", joint_names)[rorder],
        method=scalars(ref_groups, m, "method", np.uint8)[rorder],
        cmd_ns=cmd_ns,
        cmd_t=np.asarray(cmd_ns * 1e-9, dtype=np.float64),
        cmd_step=scalars(cmd_groups, k, "step", np.uint64)[corder],
        tau=columns(cmd_groups, k, "effort", joint_names)[corder],
        topics=topics,
        msgtypes=msgtypes,
        diagnostics=diagnostics,
        start_ns=start_ns,
        end_ns=end_ns,
    )
