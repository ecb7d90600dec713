"""Repair a bag whose recorder was killed: ``rehab bag recover`` (what ``ros2 bag reindex`` does).

A killed recorder leaves an MCAP file without summary or footer (and no
metadata.yaml): rosbags and the mcap library refuse it. :func:`recover_bag`
copies every message of its complete records (:mod:`rehab_bag.mcap_scan`),
with the file's own schemas, channels, QoS, log and publish times and
sequence numbers, through :class:`~rehab_bag.writer.SessionBagWriter` into
a new file beside it, which is then closed as a normal bag is (summary,
footer, ``rosbag2`` metadata record, metadata.yaml) and fsynced, and only
then put in the old file's place (an atomic rename). The original survives
until the copy is complete; killed half-way, recover leaves the bag as it
was and can be run again. With ``keep`` the original stays beside the
repaired file as ``<name>.mcap.unclosed``.

A complete MCAP file (it has its footer) in a directory without
metadata.yaml only gets the metadata.yaml, from the file's summary; a bag
that is closed is left alone. SQLite bags are not handled (``ros2 bag
reindex`` is the tool for those).
"""
from __future__ import annotations

import fcntl
import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys.store import Typestore

from rehab_bag.bag_files import BagFiles
from rehab_bag.mcap_scan import McapScanError, UnclosedMcapReader, has_footer, segment_messages
from rehab_bag.metadata import METADATA_FILE, TopicEntry, bag_metadata, write_metadata
from rehab_bag.source import BagReadError, explain, open_source
from rehab_bag.typestore import rehab_typestore
from rehab_bag.writer import SessionBagWriter

__all__ = ["CRASH_NAME", "RecoverError", "Recovery", "crash_note_message", "recover_bag"]

#: suffix of the original kept by ``recover_bag(keep=True)``
KEPT_SUFFIX = ".unclosed"


class RecoverError(BagReadError):
    """The bag cannot be recovered (not an MCAP bag, nothing readable, ...)."""


@dataclass
class Recovery:
    """What :func:`recover_bag` did."""

    bag: Path
    file: Path
    #: 'closed' (nothing to do), 'metadata' (metadata.yaml written), 'rebuilt' (file and metadata)
    action: str
    messages: int = 0
    counts: dict[str, int] = field(default_factory=dict)
    start_ns: int = 0
    end_ns: int = 0
    #: bytes at the end of the old file that were no whole record (lost)
    dropped_bytes: int = 0
    #: messages on a channel whose definition was lost (not copied)
    orphans: int = 0
    #: why the scan of the old file stopped (None: at its end)
    stopped: str | None = None
    #: the old file's data section was whole (it ended with DataEnd: only the summary was missing)
    data_complete: bool = False
    kept: Path | None = None

    @property
    def duration_s(self) -> float:
        return (self.end_ns - self.start_ns) * 1e-9 if self.messages else 0.0

    def describe(self) -> str:
        """One line for the user."""
        if self.action == "closed":
            return f"{self.bag}: the bag is closed, nothing to recover ({self.messages} messages)"
        what = "wrote metadata.yaml for" if self.action == "metadata" else "recovered"
        k = len(self.counts)
        line = (f"{self.bag}: {what} {self.messages} messages on {k} topic{'' if k == 1 else 's'}, "
                f"{self.duration_s:.3f} s")
        if self.action == "rebuilt" and self.data_complete:
            line += "; the data was whole, only the summary was missing"
        elif self.action == "rebuilt":
            line += f"; {self.dropped_bytes} bytes of an unfinished record dropped"
            if self.orphans:
                line += f", {self.orphans} messages of unknown channels left out"
        if self.kept is not None:
            line += f"; the original is kept as {self.kept.name}"
        return line


def _target(path: Path) -> tuple[Path | None, Path]:
    """(bag directory or None for a bare file, its MCAP file)."""
    if not path.exists():
        raise RecoverError(f"{path} does not exist")
    if path.is_file():
        if path.suffix != ".mcap":
            raise RecoverError(f"{path}: only MCAP bags can be recovered (ros2 bag reindex handles SQLite)")
        return None, path
    mcaps = sorted(path.glob("*.mcap"))
    if not mcaps:
        if any(path.glob("*.db3")):
            raise RecoverError(f"{path}: only MCAP bags can be recovered (ros2 bag reindex handles SQLite)")
        raise RecoverError(f"{path} holds no MCAP file")
    if len(mcaps) > 1:
        raise RecoverError(f"{path} holds {len(mcaps)} MCAP files ({', '.join(p.name for p in mcaps)}): "
                           "recover one at a time (give the file)")
    return path, mcaps[0]


def _check_not_written(file: Path) -> None:
    """Refuse a file a live process is writing (the recorder holds a lock on it)."""
    with file.open("rb") as f:
        try:
            fcntl.flock(f.fileno(), fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            raise RecoverError(f"{file} is being written by a running recorder: stop it (it closes the bag "
                               "itself) or wait until it has ended") from None
        fcntl.flock(f.fileno(), fcntl.LOCK_UN)


def _fsync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _metadata_from_summary(bag: Path, file: Path, store: Typestore) -> Recovery:
    """metadata.yaml for a complete MCAP file, from its summary."""
    try:
        reader = BagFiles([file], store)
        try:
            entries = []
            for c in reader.connections:
                try:
                    digest = reader.typestore.hash_rihs01(c.msgtype)
                except Exception:  # noqa: BLE001 - a type without definition
                    digest = ""
                ext: Any = c.ext   # a rosbag2 connection (ConnectionExtRosbag2)
                entries.append(TopicEntry(c.topic, c.msgtype, c.msgcount, list(ext.offered_qos_profiles),
                                          ext.serialization_format, digest))
            count = reader.message_count
            start, end = (reader.start_time, reader.end_time - 1) if count else (0, 0)
        finally:
            reader.close()
    except Exception as exc:  # noqa: BLE001 - rosbags raises many kinds
        raise RecoverError(f"{file} is not a readable MCAP file: {explain(exc)}") from exc
    write_metadata(bag, bag_metadata(file.name, entries, start, end))
    counts: dict[str, int] = {}
    for e in entries:
        counts[e.topic] = counts.get(e.topic, 0) + e.count
    return Recovery(bag, file, "metadata", count, counts, start, end)


CRASH_NAME = "rehab up: session ended in a crash"


def crash_note_message(store: Typestore, log_ns: int, text: str) -> Any:
    """The DiagnosticArray (ERROR, ``CRASH_NAME``) that says how a session ended."""
    t = store.types
    stamp = t["builtin_interfaces/msg/Time"](sec=log_ns // 1_000_000_000, nanosec=log_ns % 1_000_000_000)
    status = t["diagnostic_msgs/msg/DiagnosticStatus"](level=2, name=CRASH_NAME, message=text,
                                                       hardware_id="rehab_bag", values=[])
    return t["diagnostic_msgs/msg/DiagnosticArray"](header=t["std_msgs/msg/Header"](stamp=stamp, frame_id=""),
                                                    status=[status])


def _crash_note(writer: SessionBagWriter, store: Typestore, log_ns: int, text: str, channel: int | None) -> None:
    """An ERROR on /diagnostics at the bag's last log time: how the session ended."""
    msg = crash_note_message(store, log_ns, text)
    if channel is None:
        writer.add_topic("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray")
        writer.write("/diagnostics", log_ns, msg)
    else:
        writer.write_channel(channel, log_ns, store.serialize_cdr(msg, "diagnostic_msgs/msg/DiagnosticArray"), log_ns)


def _rebuild(bag: Path | None, file: Path, store: Typestore, keep: bool, ended: str | None = None) -> Recovery:
    """Copy the complete records of ``file`` into a closed MCAP file and put it in its place."""
    _check_not_written(file)
    try:
        reader = UnclosedMcapReader(file, store)
    except (McapScanError, OSError) as exc:
        raise RecoverError(f"{file}: {exc}") from exc
    scan = reader.scan
    if not scan.channels:
        reader.close()
        raise RecoverError(f"{file}: nothing to recover: no channel and no message survived "
                           f"({scan.size} bytes{', ' + scan.stopped if scan.stopped else ''})")
    work = (bag if bag is not None else file.parent) / f".{file.stem}.recovering"
    if work.exists():
        shutil.rmtree(work)  # a recover killed before
    rec = Recovery(bag if bag is not None else file, file, "rebuilt", dropped_bytes=scan.unread_bytes,
                   stopped=scan.stopped, data_complete=scan.complete)
    try:
        writer = SessionBagWriter(work, reader.typestore, file_name=file.name, chunk_wall_s=float("inf"))
        ids: dict[int, int] = {}
        for cid, (sid, topic, encoding, meta) in sorted(scan.channels.items()):
            name, schema_encoding, data = scan.schemas.get(sid, ("", "", b""))
            try:
                digest = reader.typestore.hash_rihs01(name)
            except Exception:  # noqa: BLE001 - a type without definition
                digest = ""
            ids[cid] = writer.add_channel(topic, name, parse_qos(meta.get("offered_qos_profiles", "")),
                                          schema_encoding=schema_encoding, schema_data=data,
                                          serialization_format=encoding, digest=digest, channel_metadata=meta)
        topic_of = {cid: ch[1] for cid, ch in scan.channels.items()}
        last_ns = 0
        with file.open("rb") as f:
            for seg in scan.segments:
                for cid, seq, log, pub, payload in segment_messages(f, seg):
                    if cid not in ids:
                        rec.orphans += 1
                        continue
                    writer.write_channel(ids[cid], log, payload, pub, seq)
                    rec.counts[topic_of[cid]] = rec.counts.get(topic_of[cid], 0) + 1
                    last_ns = max(last_ns, log)
        if ended:
            diag = next((ids[c] for c, topic in topic_of.items() if topic == "/diagnostics" and c in ids), None)
            _crash_note(writer, reader.typestore, last_ns, ended, diag)
            rec.counts["/diagnostics"] = rec.counts.get("/diagnostics", 0) + 1
        writer.close()
    except BaseException:
        reader.close()
        shutil.rmtree(work, ignore_errors=True)
        raise
    reader.close()
    rec.messages = sum(rec.counts.values())
    info = writer.metadata()
    rec.start_ns = info["starting_time"]["nanoseconds_since_epoch"]
    rec.end_ns = rec.start_ns + info["duration"]["nanoseconds"]
    new_file = work / file.name
    _fsync(new_file)
    if keep:
        rec.kept = file.with_name(file.name + KEPT_SUFFIX)
        os.replace(file, rec.kept)
    os.replace(new_file, file)
    if bag is not None:
        os.replace(work / METADATA_FILE, bag / METADATA_FILE)
    shutil.rmtree(work)
    return rec


def recover_bag(path: Path | str, typestore: Typestore | None = None, *, keep: bool = False,
                ended: str | None = None) -> Recovery:
    """Make the bag ``path`` readable again; see the module docstring.

    Args:
        path: a bag directory (one MCAP file) or an .mcap file.
        typestore: types for files without embedded definitions.
        keep: keep the unclosed original as ``<name>.mcap.unclosed``.
        ended: how the session ended (``rehab up``: the process that died
            and its exit code): written into the rebuilt bag as its last
            message, an ERROR on /diagnostics (``rehab up: session ended in
            a crash``), so the bag itself says so.

    Raises:
        RecoverError: not an MCAP bag, or nothing in it can be read.
    """
    path = Path(path)
    store = typestore if typestore is not None else rehab_typestore()
    bag, file = _target(path)
    if not has_footer(file):
        rec = _rebuild(bag, file, store, keep, ended)
    elif bag is not None and not (bag / METADATA_FILE).is_file():
        rec = _metadata_from_summary(bag, file, store)
    else:
        try:
            reader = BagFiles([file], store)
            count = reader.message_count
            reader.close()
        except Exception as exc:  # noqa: BLE001 - rosbags raises many kinds
            raise RecoverError(f"{file} has its footer but is not readable: {explain(exc)}") from exc
        return Recovery(path, file, "closed", count)
    _check(path, rec, store)
    return rec


def _check(path: Path, rec: Recovery, store: Typestore) -> None:
    """The repaired bag opens as every command opens it and holds what was copied."""
    try:
        reader, _ = open_source(path, store, read_unclosed=False)
        count = reader.message_count
        reader.close()
    except Exception as exc:  # noqa: BLE001 - rosbags raises many kinds
        raise RecoverError(f"{path}: the repaired bag does not open: {explain(exc)}") from exc
    if count != rec.messages:
        raise RecoverError(f"{path}: the repaired bag holds {count} messages, {rec.messages} were copied")
