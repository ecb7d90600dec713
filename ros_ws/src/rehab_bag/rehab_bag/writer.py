"""Session bag writer: a rosbag2 directory (metadata.yaml + one .mcap file).

A thin layer over :class:`rosbags.rosbag2.Writer` with the MCAP storage
plugin, so the result is what ``ros2 bag record -s mcap`` produces and what
``ros2 bag info``/``play``, rosbags and MCAP viewers open: one schema per
message type (``ros2msg`` encoding, the definition generated from the
typestore), one channel per topic with its offered QoS profiles, CDR
payloads, and message counts in metadata.yaml that match the file.

No rclpy import: the recorder node hands over the raw CDR bytes of its
serialized subscriptions.
"""
from __future__ import annotations

import struct
from collections.abc import Sequence
from pathlib import Path
from types import TracebackType
from typing import Any

from rosbags.interfaces import Connection, Qos
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys.store import Typestore

from rehab_bag.typestore import rehab_typestore

__all__ = [
    "BAG_VERSION",
    "SessionBagWriter",
    "has_leading_stamp",
    "stamp_ns_from_cdr",
]

#: rosbag2 metadata version written (the newest rosbags supports; Jazzy's).
BAG_VERSION: int = int(getattr(Writer, "VERSION_LATEST", 9))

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
    return sec * 1_000_000_000 + nanosec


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


class SessionBagWriter:
    """Write one session as a rosbag2 MCAP bag directory.

    The bag is opened on construction and finalised (MCAP summary and
    metadata.yaml written) by :meth:`close` or on leaving the ``with``
    block — also when the block raises, so a session cut short by an error
    still leaves a readable bag.

    Example::

        with SessionBagWriter(Path("bags/s1")) as bag:
            bag.add_topic("/joint_states", "sensor_msgs/msg/JointState")
            bag.write_raw("/joint_states", stamp_ns, cdr_bytes)
    """

    def __init__(self, path: Path | str, typestore: Typestore | None = None) -> None:
        """Create the bag directory ``path``.

        Args:
            path: bag directory to create; it must not exist.
            typestore: types for the schemas and :meth:`write`; defaults to
                :func:`~rehab_bag.typestore.rehab_typestore`.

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
        self._writer = Writer(self.path, version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP)
        self._writer.open()
        self._connections: dict[str, Connection] = {}
        self._counts: dict[str, int] = {}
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
        if topic in self._connections:
            raise ValueError(f"topic {topic!r} was already added to bag {self.path}")
        if msgtype not in self.typestore.fielddefs:
            raise ValueError(
                f"unknown message type {msgtype!r} for topic {topic!r}: not in the typestore"
            )
        qos: Sequence[Qos] = parse_qos(qos_profiles) if qos_profiles else ()
        conn = self._writer.add_connection(
            topic, msgtype, typestore=self.typestore, offered_qos_profiles=qos
        )
        self._connections[topic] = conn
        self._counts[topic] = 0

    @property
    def topics(self) -> dict[str, str]:
        """Registered topics and their message types."""
        return {t: c.msgtype for t, c in self._connections.items()}

    @property
    def counts(self) -> dict[str, int]:
        """Messages written so far, per topic (a copy)."""
        return dict(self._counts)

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
            conn = self._connections[topic]
        except KeyError:
            raise KeyError(
                f"topic {topic!r} not added to bag {self.path}; call add_topic first"
            ) from None
        self._writer.write(conn, int(log_time_ns), cdr)
        self._counts[topic] += 1

    def write(self, topic: str, log_time_ns: int, msg: Any) -> None:
        """Serialize a rosbags message object to CDR and write it."""
        self._check_open()
        try:
            msgtype = self._connections[topic].msgtype
        except KeyError:
            raise KeyError(
                f"topic {topic!r} not added to bag {self.path}; call add_topic first"
            ) from None
        self.write_raw(topic, log_time_ns, self.typestore.serialize_cdr(msg, msgtype))

    # -- lifetime ---------------------------------------------------------
    @property
    def closed(self) -> bool:
        """True once :meth:`close` has run."""
        return self._closed

    def close(self) -> None:
        """Finalise the MCAP file and write metadata.yaml (idempotent)."""
        if self._closed:
            return
        self._closed = True
        self._writer.close()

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
