"""Read any rosbag2 bag (MCAP or SQLite) as a stream: :class:`BagStream`.

:class:`BagStream` opens the bag (:func:`rehab_bag.source.open_source`: its
storage files as ``ros2 bag`` reads them, any metadata version 1-9, MCAP or
SQLite; the bag's own message definitions first, the project's typestore
for the types it does not define; a topic it cannot decode is listed, not
fatal) and reads it in log-time order: raw, deserialised, or in chunks of
numpy columns (:mod:`rehab_bag.cdr_columns`), each topic timed by its header
stamps or, where they are not set, its log times
(:class:`~rehab_bag.time_check.TimeCheck`).
"""
from __future__ import annotations

import functools
from collections.abc import Generator, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.typesys.store import Typestore

from rehab_bag.bag_files import count_differences
from rehab_bag.cdr_columns import decode_topic
from rehab_bag.metadata import METADATA_FILE, BagMetadata, MetadataError, read_metadata
from rehab_bag.source import BagReadError, explain, open_source
from rehab_bag.time_check import TimeCheck
from rehab_bag.topic_chunk import TopicChunk, TopicSpec
from rehab_bag.typestore import rehab_typestore

__all__ = ["BagStream", "TopicInfo"]


@dataclass
class TopicInfo:
    """One topic of a bag: type, message count, offered QoS profiles."""

    topic: str
    msgtype: str
    count: int
    #: rosbags ``Qos`` tuples as recorded (empty when the bag has none)
    qos: list[Any] = field(default_factory=list)


class BagStream:
    """An open bag, read in log-time order: the project's one way to read a bag.

    Any rosbag2 bag (MCAP or SQLite, any metadata version, a directory or
    one file) is read from its storage files
    (:class:`~rehab_bag.bag_files.BagFiles`); a ROS 1 bag is refused with
    the command that converts it; an MCAP bag that was never closed (the recorder was killed:
    no footer) is refused with the command that repairs it, or — with
    ``read_unclosed`` or inside :func:`reading_unclosed_bags` — read by a
    scan of its complete records (:mod:`rehab_bag.mcap_scan`), and
    :attr:`unclosed` says what was read. Three ways to read:
    :meth:`messages` (raw CDR), :meth:`decoded` (rosbags message objects)
    and :meth:`chunks` (numeric fields as numpy columns, vectorised).

    Example::

        with BagStream(path) as bag:
            specs = {JOINT_STATES: TopicSpec(TYPES[JOINT_STATES], ("position",))}   # rehab_contracts.topics
            for chunk in bag.chunks(specs):
                q = chunk[JOINT_STATES].columns("position", names)

    Raises:
        BagReadError: not a readable bag (also while reading: a file cut
            short is found only when its messages are read).
    """

    def __init__(self, path: Path | str, typestore: Typestore | None = None, *,
                 read_unclosed: bool | None = None) -> None:
        """Open ``path``.

        Args:
            typestore: types for bags without embedded definitions; defaults
                to :func:`~rehab_bag.typestore.rehab_typestore`.
            read_unclosed: read a bag that was never closed (True) or refuse
                it (False); None: read it only inside
                :func:`reading_unclosed_bags`.
        """
        self.path = Path(path)
        self._store = typestore if typestore is not None else rehab_typestore()
        self.reader, self.unclosed = open_source(self.path, self._store, read_unclosed)
        self.topics: dict[str, TopicInfo] = {}
        for conn in self.reader.connections:
            info = self.topics.get(conn.topic)
            qos = list(getattr(conn.ext, "offered_qos_profiles", None) or [])
            if info is None:
                self.topics[conn.topic] = TopicInfo(conn.topic, conn.msgtype, conn.msgcount, qos)
            else:
                info.count += conn.msgcount
                info.qos.extend(qos)
        self.message_count = int(self.reader.message_count)
        self.start_ns = int(self.reader.start_time) if self.message_count else 0
        self.end_ns = int(self.reader.end_time) if self.message_count else 0
        #: (topic, type in the bag, type expected) of topics skipped by :meth:`chunks`
        self.mismatched: list[tuple[str, str, str]] = []
        self.messages_read = 0
        #: topic -> why its messages cannot be decoded (skipped by :meth:`chunks` and :meth:`decoded`)
        self.undecodable: dict[str, str] = dict(getattr(self.reader, "undecodable", {}) or {})
        #: topic -> why it is decoded with the project's definition of its type, not the bag's
        self.substituted: dict[str, str] = dict(getattr(self.reader, "substituted", {}) or {})
        #: messages per topic as metadata.yaml lists them (None: no metadata.yaml, or not known)
        self.declared: dict[str, int] | None = getattr(self.reader, "declared", None)
        #: messages decoded per topic by :meth:`chunks`
        self.read_counts: dict[str, int] = {}
        #: per topic read by :meth:`chunks` (not ``objects`` specs): the time used and how it runs
        self.time: dict[str, TimeCheck] = {}

    def count_notes(self) -> list[str]:
        """Where metadata.yaml's message counts differ from what the storage holds ([] if they agree)."""
        return count_differences(self.declared, {t: i.count for t, i in self.topics.items()})

    @property
    def storage(self) -> str:
        """'mcap' or 'sqlite3' (from metadata.yaml or the file's suffix)."""
        if self.unclosed is not None:
            return "mcap"
        files = getattr(self.reader, "files", None)
        if files:  # BagFiles: what the storage files are
            kinds = {{".mcap": "mcap", ".db3": "sqlite3"}.get(f.suffix, f.suffix) for f in files}
            return kinds.pop() if len(kinds) == 1 else "+".join(sorted(kinds))
        return self.metadata.storage if self.metadata is not None else ""

    @functools.cached_property
    def metadata(self) -> BagMetadata | None:
        """The bag's metadata.yaml (None without one, or when it cannot be read)."""
        meta = getattr(self.reader, "metadata", None)
        if isinstance(meta, BagMetadata):
            return meta
        if not (self.path / METADATA_FILE).is_file():
            return None
        try:
            return read_metadata(self.path)
        except MetadataError:
            return None

    @property
    def distro(self) -> str:
        """The ROS distribution metadata.yaml names ('' when it does not: before Iron, or no metadata)."""
        return self.metadata.ros_distro if self.metadata is not None else ""

    @property
    def metadata_version(self) -> int | None:
        """The metadata.yaml version (None without metadata.yaml)."""
        return self.metadata.version if self.metadata is not None else None

    @property
    def typestore(self) -> Typestore:
        """The types messages are decoded with (the bag's own, then the project's)."""
        store: Typestore = self.reader.typestore
        return store

    def _connections(self, topics: Iterable[str] | None) -> list[Any]:
        """The connections of ``topics`` (all if None)."""
        wanted = None if topics is None else set(topics)
        return [c for c in self.reader.connections if wanted is None or c.topic in wanted]

    def _read(self, conns: list[Any], start_ns: int | None, stop_ns: int | None
              ) -> Iterator[tuple[Any, int, bytes]]:
        """(connection, log time, CDR) from the reader; its errors as :class:`BagReadError`."""
        if not conns:
            return
        read = 0
        try:
            for conn, log_ns, raw in self.reader.messages(connections=conns, start=start_ns, stop=stop_ns):
                read += 1
                yield conn, int(log_ns), raw if isinstance(raw, bytes) else bytes(raw)
        except Exception as exc:  # noqa: BLE001 - rosbags raises many kinds for corrupt data
            raise BagReadError(f"{self.path}: reading failed after {read} messages: {explain(exc)}") from exc

    def messages(self, topics: Iterable[str] | None = None, start_ns: int | None = None,
                 stop_ns: int | None = None) -> Iterator[tuple[str, int, bytes]]:
        """(topic, log time [ns], CDR bytes) of ``topics`` (None: all), start ≤ log time < stop.

        In log-time order (equal log times in recording order).
        """
        for conn, log_ns, raw in self._read(self._connections(topics), start_ns, stop_ns):
            yield conn.topic, log_ns, raw

    def decoded(self, topics: Iterable[str] | None = None, start_ns: int | None = None,
                stop_ns: int | None = None) -> Generator[tuple[str, int, Any], None, None]:
        """As :meth:`messages`, each message deserialised (a rosbags message object)."""
        store = self.reader.typestore
        conns = [c for c in self._connections(topics) if c.topic not in self.undecodable]
        for conn, log_ns, raw in self._read(conns, start_ns, stop_ns):
            yield conn.topic, log_ns, store.deserialize_cdr(raw, conn.msgtype)

    def deserialize(self, raw: bytes, msgtype: str) -> Any:
        """One CDR message of ``msgtype`` as a rosbags message object."""
        return self.reader.typestore.deserialize_cdr(raw, msgtype)

    def chunks(
        self, specs: Mapping[str, TopicSpec], chunk_messages: int = 20000
    ) -> Iterator[dict[str, TopicChunk]]:
        """Decoded chunks of at most ``chunk_messages`` messages of the ``specs`` topics.

        A topic whose type in the bag is not its spec's is skipped and listed
        in :attr:`mismatched`, one the bag cannot decode is skipped (it is in
        :attr:`undecodable`). Topics without messages in a chunk are absent
        from it. The time of each message (:meth:`TopicChunk.stamps_ns`) is
        chosen per topic (:class:`TimeCheck`, in :attr:`time`).
        """
        conns = []
        for conn in self.reader.connections:
            spec = specs.get(conn.topic)
            if spec is None or conn.topic in self.undecodable:
                continue
            if conn.msgtype != spec.msgtype:
                item = (conn.topic, conn.msgtype, spec.msgtype)
                if item not in self.mismatched:
                    self.mismatched.append(item)
                continue
            conns.append(conn)
        if not conns:
            return
        store = self.reader.typestore
        topics = sorted({c.topic for c in conns})
        raws: dict[str, list[bytes]] = {t: [] for t in topics}
        logs: dict[str, list[int]] = {t: [] for t in topics}
        # per connection: the bound append methods of its topic's lists
        sinks = {id(c): (raws[c.topic].append, logs[c.topic].append) for c in conns}
        pending = 0

        def flush() -> dict[str, TopicChunk]:
            out = {}
            for topic in topics:
                if raws[topic]:
                    out[topic] = self._timed(self._decode(topic, specs[topic], raws[topic], logs[topic], store))
                    self.read_counts[topic] = self.read_counts.get(topic, 0) + out[topic].n
                    raws[topic].clear()
                    logs[topic].clear()
            return out

        try:
            for conn, log_ns, raw in self.reader.messages(connections=conns):
                add_raw, add_log = sinks.get(id(conn)) or (raws[conn.topic].append, logs[conn.topic].append)
                add_raw(raw)
                add_log(log_ns)
                pending += 1
                if pending >= chunk_messages:
                    self.messages_read += pending
                    pending = 0
                    yield flush()
        except BagReadError:
            raise
        except Exception as exc:  # noqa: BLE001 - rosbags raises many kinds for corrupt data
            raise BagReadError(
                f"{self.path}: reading failed after {self.messages_read + pending} messages: {explain(exc)}"
            ) from exc
        self.messages_read += pending
        if pending:
            yield flush()

    def _timed(self, chunk: TopicChunk) -> TopicChunk:
        """Set the chunk's time per its topic's :class:`TimeCheck` (the first chunk decides)."""
        if chunk.spec.objects:
            return chunk
        stamps = chunk.header_ns()
        check = self.time.get(chunk.topic)
        if check is None:
            check = self.time[chunk.topic] = TimeCheck.first(chunk.topic, stamps)
        chunk.time_ns = chunk.log_ns if check.log_time else stamps
        check.add(chunk.time_ns)
        return chunk

    @staticmethod
    def _decode(topic: str, spec: TopicSpec, items: list[bytes], logs: list[int],
                store: Typestore) -> TopicChunk:
        log_ns = np.asarray(logs, dtype=np.int64)
        if spec.objects:
            msgs = [store.deserialize_cdr(raw, spec.msgtype) for raw in items]
            return TopicChunk(topic, spec, len(items), messages=msgs, log_ns=log_ns)
        fields = (spec.stamp + ".sec", spec.stamp + ".nanosec") + tuple(spec.fields)
        groups = decode_topic(items, spec.msgtype, store, fields, spec.names_path, spec.strings)
        return TopicChunk(topic, spec, len(items), groups=groups, log_ns=log_ns)

    def close(self) -> None:
        self.reader.close()

    def __enter__(self) -> BagStream:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
