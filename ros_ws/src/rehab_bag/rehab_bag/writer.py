"""Session bag writer: a rosbag2 directory (metadata.yaml + one .mcap file).

A layer over the ``mcap`` library's :class:`mcap.writer.Writer`, so the
result is what ``ros2 bag record -s mcap`` produces and what ``ros2 bag
info``/``play``, rosbags and MCAP viewers open: profile ``ros2``, one schema
per message type (``ros2msg`` encoding, the definition generated from the
typestore), one channel per topic with its offered QoS profiles, CDR
payloads, and at close the summary, the ``rosbag2`` metadata record and a
metadata.yaml whose counts match the file (:mod:`rehab_bag.metadata`).

Bounded loss: the messages go into chunks of at most ``chunk_s`` of log
time (and ``chunk_wall_s`` of wall time, and 1 MiB); each chunk, with its
message index, is handed to the operating system when it is complete
(flushed, not fsynced). A writer killed without warning (SIGKILL, OOM)
therefore leaves every complete chunk on disk and loses only the chunk
being filled; :func:`rehab_bag.recover.recover_bag` rebuilds the summary and
metadata.yaml from what is there. (A machine that loses power can lose what
the OS had not yet written back.)

No rclpy import: the recorder node hands over the raw CDR bytes of its
serialized subscriptions.
"""
from __future__ import annotations

import fcntl
import struct
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any, BinaryIO

from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer
from rosbags.interfaces import Qos
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys.store import Typestore

from rehab_bag.metadata import BAG_VERSION, TopicEntry, bag_metadata, dump_yaml, qos_yaml, write_metadata
from rehab_bag.typestore import msgdef_for, rehab_typestore

__all__ = [
    "BAG_VERSION",
    "CHUNK_S",
    "SessionBagWriter",
    "has_leading_stamp",
    "stamp_ns_from_cdr",
]

#: log time one chunk spans at most [s]: what a killed writer loses at most
CHUNK_S = 0.1
#: bytes of messages after which a chunk is closed regardless of time
CHUNK_BYTES = 1 << 20
LIBRARY = f"rehab_bag ({LIBRARY_IDENTIFIER})"

_STAMP_TYPES = frozenset({"std_msgs/msg/Header", "builtin_interfaces/msg/Time"})
_SEC_NSEC_LE = struct.Struct("<iI")
_SEC_NSEC_BE = struct.Struct(">iI")


def stamp_ns_from_cdr(cdr: bytes | bytearray | memoryview) -> int | None:
    """Leading ``builtin_interfaces/Time`` of a CDR message, in nanoseconds.

    For messages whose first field is a ``std_msgs/Header`` or a
    ``builtin_interfaces/Time`` (JointState, WrenchStamped, DiagnosticArray,
    rosgraph_msgs/Clock, all rehab_msgs but PatientProfile) the ``sec``
    (int32) and ``nanosec`` (uint32) fields follow the 4-byte CDR
    encapsulation header directly. The second header byte selects the byte
    order (0x01 little endian, 0x00 big endian).

    Returns:
        ``sec * 10**9 + nanosec``, or None when the buffer is too short or
        its encapsulation is not plain CDR. For types without a leading stamp
        the result is meaningless: check :func:`has_leading_stamp` first.
    """
    if len(cdr) < 12 or cdr[0] != 0 or cdr[1] not in (0, 1):
        return None
    fmt = _SEC_NSEC_LE if cdr[1] == 1 else _SEC_NSEC_BE
    sec, nanosec = fmt.unpack_from(cdr, 4)
    return int(sec) * 1_000_000_000 + int(nanosec)


def has_leading_stamp(msgtype: str, typestore: Typestore | None = None) -> bool:
    """Whether the first field of ``msgtype`` is a Header or a Time.

    Such messages carry their stamp where :func:`stamp_ns_from_cdr` reads it.
    """
    store = typestore if typestore is not None else rehab_typestore()
    if msgtype in _STAMP_TYPES:
        return True
    fielddef = store.fielddefs.get(msgtype)
    if not fielddef or not fielddef[1]:
        return False
    _, desc = fielddef[1][0]
    # desc is (Nodetype.NAME, 'pkg/msg/Type') for a nested message field.
    return isinstance(desc[1], str) and desc[1] in _STAMP_TYPES


@dataclass
class _Channel:
    topic: str
    msgtype: str
    qos: list[Qos]
    serialization_format: str
    digest: str
    count: int = 0
    extra: dict[str, str] = field(default_factory=dict)


class SessionBagWriter:
    """Write one session as a rosbag2 MCAP bag directory.

    The bag is opened on construction and finalised (MCAP summary and
    metadata.yaml written) by :meth:`close` or on leaving the ``with``
    block — also when the block raises, so a session cut short by an error
    still leaves a readable bag. Killed without :meth:`close`, it leaves the
    complete chunks (all but the last ``chunk_s`` of log time) for
    :func:`~rehab_bag.recover.recover_bag`.

    Example::

        with SessionBagWriter(Path("bags/s1")) as bag:
            bag.add_topic("/joint_states", "sensor_msgs/msg/JointState")
            bag.write_raw("/joint_states", stamp_ns, cdr_bytes)
    """

    def __init__(self, path: Path | str, typestore: Typestore | None = None, *, chunk_s: float = CHUNK_S,
                 chunk_wall_s: float = CHUNK_S, file_name: str | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        """Create the bag directory ``path``.

        Args:
            path: bag directory to create; it must not exist.
            typestore: types for the schemas and :meth:`write`; defaults to
                :func:`~rehab_bag.typestore.rehab_typestore`.
            chunk_s: a chunk is written when its messages span this much
                log time [s].
            chunk_wall_s: ... or when it has been open this long [s] (see
                :meth:`flush_if_due` for a writer that receives nothing).
            file_name: the MCAP file's name; default ``<dir name>.mcap``.
            clock: wall clock [s] for ``chunk_wall_s``.

        Raises:
            FileExistsError: ``path`` exists already (bags are never
                overwritten).
        """
        self.path = Path(path)
        if self.path.exists():
            raise FileExistsError(
                f"bag directory {self.path} exists already; refusing to overwrite it "
                "(choose a new session name or remove the old bag)"
            )
        self.typestore: Typestore = typestore if typestore is not None else rehab_typestore()
        self.path.mkdir(parents=True)
        self.file = self.path / (file_name or f"{self.path.name}.mcap")
        self._stream: BinaryIO = self.file.open("xb")
        # held while the file is written (the OS drops it when the process dies):
        # recover_bag refuses a file that is locked
        fcntl.flock(self._stream.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        self._mcap = Writer(self._stream, chunk_size=CHUNK_BYTES, compression=CompressionType.NONE)
        self._mcap.start(profile="ros2", library=LIBRARY)
        self._stream.flush()
        self._chunk_ns = int(chunk_s * 1e9)
        self._chunk_wall_s = float(chunk_wall_s)
        self._clock = clock
        self._chunk_first_ns: int | None = None  # log time of the open chunk's first message
        self._chunk_opened = 0.0
        self._schemas: dict[tuple[str, str, bytes], int] = {}
        self._channels: dict[int, _Channel] = {}
        self._by_topic: dict[str, int] = {}
        self._start_ns = 2**63
        self._end_ns = 0
        self._closed = False

    # -- topics -----------------------------------------------------------
    def add_topic(self, topic: str, msgtype: str, qos_profiles: str = "") -> None:
        """Register ``topic`` with message type ``msgtype``.

        Args:
            topic: topic name, e.g. ``/joint_states``.
            msgtype: ``pkg/msg/Type``, e.g. ``sensor_msgs/msg/JointState``;
                must be known to the typestore.
            qos_profiles: offered QoS profiles as rosbag2 YAML (a list of
                profile mappings, as in metadata.yaml); empty for none.

        Raises:
            ValueError: topic already added, or unknown message type.
            RuntimeError: the bag is closed.
        """
        self._check_open()
        if topic in self._by_topic:
            raise ValueError(f"topic {topic!r} was already added to bag {self.path}")
        if msgtype not in self.typestore.fielddefs:
            raise ValueError(
                f"unknown message type {msgtype!r} for topic {topic!r}: not in the typestore"
            )
        qos: Sequence[Qos] = parse_qos(qos_profiles) if qos_profiles else ()
        self._by_topic[topic] = self.add_channel(topic, msgtype, qos)

    def add_channel(self, topic: str, msgtype: str, qos: Sequence[Qos] = (), *, schema_encoding: str = "ros2msg",
                    schema_data: bytes | None = None, serialization_format: str = "cdr",
                    digest: str | None = None, channel_metadata: dict[str, str] | None = None) -> int:
        """Register a channel and return its id (for :meth:`write_channel`).

        Without ``schema_data`` the definition is generated from the
        typestore; with it (copying another bag's schema) the type need not
        be known, and ``digest`` is its RIHS01 hash ('' if unknown).
        ``channel_metadata`` replaces the channel's metadata (default: the
        ``offered_qos_profiles`` of ``qos``).
        """
        self._check_open()
        if schema_data is None:
            schema_data = msgdef_for(self.typestore, msgtype).encode()
        if digest is None:
            try:
                digest = self.typestore.hash_rihs01(msgtype)
            except Exception:  # noqa: BLE001 - a type the typestore cannot hash
                digest = ""
        key = (msgtype, schema_encoding, schema_data)
        sid = self._schemas.get(key)
        if sid is None:
            sid = self._schemas[key] = self._mcap.register_schema(msgtype, schema_encoding, schema_data)
        meta = dict(channel_metadata) if channel_metadata is not None else {"offered_qos_profiles": qos_yaml(qos)}
        cid = self._mcap.register_channel(topic, serialization_format, sid, meta)
        self._channels[cid] = _Channel(topic, msgtype, list(qos), serialization_format, digest)
        return cid

    @property
    def topics(self) -> dict[str, str]:
        """Registered topics and their message types."""
        return {c.topic: c.msgtype for c in self._channels.values()}

    @property
    def counts(self) -> dict[str, int]:
        """Messages written so far, per topic (a copy)."""
        out: dict[str, int] = {}
        for c in self._channels.values():
            out[c.topic] = out.get(c.topic, 0) + c.count
        return out

    # -- writing ----------------------------------------------------------
    def write_raw(self, topic: str, log_time_ns: int, cdr: bytes | bytearray | memoryview) -> None:
        """Write already CDR-serialized bytes (with encapsulation header).

        Args:
            topic: a topic added with :meth:`add_topic`.
            log_time_ns: log (and publish) time of the record [ns].
            cdr: the serialized message, as a raw rclpy subscription gets it.
        """
        self._check_open()
        try:
            cid = self._by_topic[topic]
        except KeyError:
            raise KeyError(
                f"topic {topic!r} not added to bag {self.path}; call add_topic first"
            ) from None
        self.write_channel(cid, log_time_ns, cdr)

    def write_channel(self, channel_id: int, log_time_ns: int, data: bytes | bytearray | memoryview,
                      publish_time_ns: int | None = None, sequence: int = 0) -> None:
        """Write one message record on a channel of :meth:`add_channel`."""
        self._check_open()
        log = int(log_time_ns)
        if self._chunk_first_ns is None:
            self._chunk_first_ns = log
            self._chunk_opened = self._clock()
        self._mcap.add_message(channel_id, log, bytes(data), log if publish_time_ns is None else int(publish_time_ns),
                               sequence)
        self._channels[channel_id].count += 1
        if log < self._start_ns:
            self._start_ns = log
        if log > self._end_ns:
            self._end_ns = log
        if (log - self._chunk_first_ns >= self._chunk_ns
                or self._clock() - self._chunk_opened >= self._chunk_wall_s):
            self.flush()

    def write(self, topic: str, log_time_ns: int, msg: Any) -> None:
        """Serialize a rosbags message object to CDR and write it."""
        self._check_open()
        try:
            msgtype = self._channels[self._by_topic[topic]].msgtype
        except KeyError:
            raise KeyError(
                f"topic {topic!r} not added to bag {self.path}; call add_topic first"
            ) from None
        self.write_raw(topic, log_time_ns, self.typestore.serialize_cdr(msg, msgtype))

    def flush(self) -> None:
        """Write the open chunk and its message index, and hand them to the OS (no fsync)."""
        self._check_open()
        self._mcap.flush()
        self._chunk_first_ns = None

    def flush_if_due(self) -> bool:
        """:meth:`flush` if the open chunk has been open ``chunk_wall_s``; whether it did."""
        if self._closed or self._chunk_first_ns is None:
            return False
        if self._clock() - self._chunk_opened < self._chunk_wall_s:
            return False
        self.flush()
        return True

    # -- lifetime ---------------------------------------------------------
    @property
    def closed(self) -> bool:
        """True once :meth:`close` has run."""
        return self._closed

    def metadata(self) -> dict[str, Any]:
        """The bag's metadata.yaml mapping as it stands."""
        entries = [TopicEntry(c.topic, c.msgtype, c.count, c.qos, c.serialization_format, c.digest)
                   for c in self._channels.values()]
        return bag_metadata(self.file.name, entries, self._start_ns, self._end_ns)

    def close(self) -> None:
        """Finalise the MCAP file (summary, footer) and write metadata.yaml (idempotent)."""
        if self._closed:
            return
        self._closed = True
        info = self.metadata()
        self._mcap.flush()
        self._mcap.add_metadata("rosbag2", {"serialized_metadata": dump_yaml(info).strip()})
        self._mcap.finish()
        self._stream.close()
        write_metadata(self.path, info)

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError(f"bag {self.path} is closed")

    def __enter__(self) -> SessionBagWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def __del__(self) -> None:  # pragma: no cover - best effort
        try:
            if not getattr(self, "_closed", True):
                self.close()
        except Exception:  # noqa: BLE001
            pass
