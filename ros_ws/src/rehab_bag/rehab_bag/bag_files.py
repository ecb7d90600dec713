"""A closed rosbag2 bag read from its storage files, as ``ros2 bag`` reads it.

rosbags' directory reader takes the topics from metadata.yaml and reads a
storage file's messages only for the topics whose QoS text equals the
metadata's; a Foxy-era bag (metadata version 4-5) often writes the offered
QoS differently in the two places (``sec: 0`` against ``2147483647``) and
then reads nothing. ``ros2 bag`` (rosbag2's sequential reader) takes the
topics from the storage and matches them by name and type. So does
:class:`BagFiles`:

- the connections, their message counts and the bag's first and last log
  time come from the storage files (rosbags' per-file MCAP and SQLite
  readers), the files from metadata.yaml (any version 1-9; without the file
  list: the directory's storage files) or the one file given;
- metadata.yaml's message counts are kept in :attr:`BagFiles.declared`, to
  be compared with what the storage holds and with what was read
  (:func:`count_differences`);
- the messages of several files are merged in log-time order;
- a type recorded as ``pkg/Type`` (some early bags) is read as ``pkg/msg/Type``;
- a topic whose type cannot be decoded (its definition does not parse, it
  is defined neither in the bag nor in the project's typestore, or it is
  not CDR) is listed in :attr:`BagFiles.undecodable` with the reason
  (:func:`rehab_bag.typestore.bag_typestore`); the others are read.

A bag compressed by rosbag2 (zstd per file: decompressed into a temporary
directory while open; or per message) is read the same way.
"""
from __future__ import annotations

import heapq
import shutil
import sys
from collections.abc import Collection, Iterator
from contextlib import ExitStack
from pathlib import Path
from tempfile import TemporaryDirectory
from typing import Any

from rosbags.interfaces import Connection
from rosbags.rosbag2.storage_mcap import McapReader
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Reader
from rosbags.typesys.store import Typestore

from rehab_bag.metadata import BagMetadata

if sys.version_info >= (3, 14):  # as rosbags imports it
    from compression import zstd
else:  # pragma: no cover
    from backports import zstd
from rehab_bag.typestore import bag_typestore

__all__ = ["BagFiles", "count_differences", "full_type_name"]

_PLUGINS: dict[str, Any] = {".mcap": McapReader, ".db3": Sqlite3Reader}


class BagFiles:
    """The storage files of one bag with rosbags' ``AnyReader`` interface.

    Args:
        files: the storage files (.mcap or .db3), in the bag's order.
        default_typestore: definitions of the types the bag does not define.
        metadata: the bag's metadata.yaml, if it has one.

    Raises:
        Whatever rosbags' storage readers raise for a file they cannot open.
    """

    def __init__(self, files: list[Path], default_typestore: Typestore | None,
                 metadata: BagMetadata | None = None) -> None:
        self.files = files
        self.metadata = metadata
        self._stack = ExitStack()
        self._storages: list[Any] = []
        #: (storage index, storage connection id) -> connection
        self._of: dict[tuple[int, int], Connection] = {}
        self.connections: list[Connection] = []
        mode = metadata.compression_mode if metadata is not None else ""
        self._per_message = mode == "message"
        try:
            if mode == "file":
                files = self._decompressed(files)
            self.files = files
            for k, path in enumerate(files):
                storage = _PLUGINS[path.suffix](path)
                storage.open()
                self._stack.callback(storage.close)
                self._storages.append(storage)
                for sc in storage.connections:
                    conn = sc._replace(id=len(self.connections) + 1, msgtype=full_type_name(sc.msgtype), owner=self)
                    self.connections.append(conn)
                    self._of[(k, sc.id)] = conn
        except BaseException:
            self._stack.close()
            raise
        self.typestore, self.undecodable, self.substituted = bag_typestore(self.connections, default_typestore)
        counted = [s for s in self._storages if s.metadata.message_count]
        self.message_count = sum(s.metadata.message_count for s in self._storages)
        self.start_time = min((s.metadata.start_time for s in counted), default=2**63 - 1)
        self.end_time = max((s.metadata.end_time for s in counted), default=0)

    def _decompressed(self, files: list[Path]) -> list[Path]:
        """zstd-compressed storage files (``x.mcap.zstd``) decompressed into a temporary directory."""
        tmp = Path(self._stack.enter_context(TemporaryDirectory(prefix="rehab_bag_")))
        out = []
        for path in files:
            target = tmp / path.stem
            with path.open("rb") as src, zstd.open(src, "rb") as unpacked, target.open("wb") as dst:
                shutil.copyfileobj(unpacked, dst)
            out.append(target)
        return out

    @property
    def declared(self) -> dict[str, int] | None:
        """Messages per topic as metadata.yaml lists them (None without metadata.yaml)."""
        return None if self.metadata is None else dict(self.metadata.counts)

    def messages(self, connections: Collection[Connection] = (), start: int | None = None,
                 stop: int | None = None) -> Iterator[tuple[Connection, int, bytes]]:
        """(connection, log time [ns], raw) with start ≤ log time < stop, in log-time order across files."""
        wanted = {c.id for c in (connections or self.connections)}
        sources = []
        for k, storage in enumerate(self._storages):
            own = [sc for sc in storage.connections if self._of[(k, sc.id)].id in wanted]
            if own:
                of = {sc.id: self._of[(k, sc.id)] for sc in own}
                raw_messages = storage.messages(own, start, stop)
                if self._per_message:
                    sources.append((of[sc.id], t, zstd.decompress(raw)) for sc, t, raw in raw_messages)
                else:
                    sources.append((of[sc.id], t, raw) for sc, t, raw in raw_messages)
        if len(sources) == 1:
            yield from sources[0]
        else:
            yield from heapq.merge(*sources, key=lambda m: m[1])

    def close(self) -> None:
        self._stack.close()


def full_type_name(msgtype: str) -> str:
    """``pkg/msg/Type`` for the ``pkg/Type`` some early rosbag2 bags record."""
    parts = msgtype.split("/")
    return f"{parts[0]}/msg/{parts[1]}" if len(parts) == 2 and all(parts) else msgtype


def count_differences(declared: dict[str, int] | None, held: dict[str, int], what: str = "the storage holds"
                      ) -> list[str]:
    """One sentence per topic whose count in metadata.yaml differs from ``held`` ([] if they agree)."""
    if declared is None:
        return []
    out = []
    for topic in sorted(set(declared) | set(held)):
        want, got = declared.get(topic), held.get(topic)
        if want is None:
            out.append(f"{topic} is not in metadata.yaml but {what} {got} message(s) of it")
        elif got is None:
            out.append(f"metadata.yaml lists {want} message(s) on {topic}, a topic {what} none of")
        elif want != got:
            out.append(f"metadata.yaml lists {want} message(s) on {topic}, {what} {got}")
    return out
