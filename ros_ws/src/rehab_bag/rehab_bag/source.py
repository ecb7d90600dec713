"""Where a bag's messages come from: rosbags for a closed bag, a raw scan for one never closed.

:func:`open_source` takes what the user gave (a bag directory, an .mcap or
a .db3 file) and returns an open reader with rosbags' ``AnyReader``
interface, or raises :class:`BagReadError` with a one-line reason:

- a closed bag (metadata.yaml of any version 1-9, MCAP with footer, or
  SQLite, also compressed with zstd): :class:`~rehab_bag.bag_files.BagFiles`,
  its storage files as ``ros2 bag`` reads them;
- MCAP files with their footer or .db3 files but no metadata.yaml beside
  them (written by another tool, or copied without it): read as they are —
  they are complete, only the rosbag2 wrapper is missing;
- a ROS 1 bag: refused with the command that converts it;
- an MCAP file without footer (the recorder was killed, or the file was cut
  short): *not closed*. Refused by default, with the command that repairs
  it; read by :class:`~rehab_bag.mcap_scan.UnclosedMcapReader` (what the
  complete records hold) inside :func:`reading_unclosed_bags`, which also
  collects an :class:`UnclosedBag` per bag so read, for the caller to say so.
"""
from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rosbags.typesys.store import Typestore

from rehab_bag.bag_files import BagFiles
from rehab_bag.mcap_scan import MAGIC, McapScanError, UnclosedMcapReader, has_footer
from rehab_bag.metadata import METADATA_FILE, BagMetadata, MetadataError, read_metadata

__all__ = ["BagReadError", "UnclosedBag", "explain", "open_source", "reading_unclosed_bags"]


class BagReadError(RuntimeError):
    """The path is not a readable bag, or a topic has an unexpected type."""


@dataclass(frozen=True)
class UnclosedBag:
    """A bag read although it was never closed, and what could be read of it."""

    #: the bag as given (directory or file)
    path: Path
    #: the MCAP file read
    file: Path
    #: why it counts as not closed
    reason: str
    messages: int
    #: first and last log time read [ns] (0 without messages)
    start_ns: int
    end_ns: int
    #: bytes at the end of the file that are no whole record (the lost tail)
    unread_bytes: int

    @property
    def duration_s(self) -> float:
        return (self.end_ns - self.start_ns) * 1e-9 if self.messages else 0.0

    def notice(self) -> str:
        """The one line a command prints about it."""
        return (f"bag not closed (recorder killed?): recovered {self.messages} messages, "
                f"{self.duration_s:.3f} s; run `rehab bag recover {self.path}` to repair it")


_READ_UNCLOSED: ContextVar[list[UnclosedBag] | None] = ContextVar("rehab_bag_read_unclosed", default=None)


@contextmanager
def reading_unclosed_bags() -> Iterator[list[UnclosedBag]]:
    """Within the block, bags never closed are read (not refused); yields the list of those read.

    For a command that should report what a killed recording holds
    (``rehab analyze``) without every function between it and the reader
    passing a flag on. Each bag appears once, however often it is opened.
    """
    seen: list[UnclosedBag] = []
    token = _READ_UNCLOSED.set(seen)
    try:
        yield seen
    finally:
        _READ_UNCLOSED.reset(token)


def explain(exc: BaseException) -> str:
    """rosbags' message for a broken bag, with what it usually means."""
    text = str(exc) or type(exc).__name__
    lowered = text.lower()
    if "end magic" in lowered or "footer" in lowered or "not enough bytes" in lowered or "read_exact" in lowered:
        return (f"{text} (the MCAP file is truncated: the recorder was probably killed or the disk "
                "filled before the bag was closed)")
    if "seems to be empty" in lowered:
        return f"{text} (the storage file has no data at all)"
    if "file magic" in lowered:
        return f"{text} (the storage file is not an MCAP file)"
    return text


def _starts_as_mcap(path: Path) -> bool:
    try:
        with path.open("rb") as f:
            return f.read(len(MAGIC)) == MAGIC
    except OSError:
        return False


def _metadata_files(path: Path) -> list[Path]:
    """The MCAP files a bag directory's metadata.yaml lists ([] if none or unreadable)."""
    try:
        return [f for f in read_metadata(path).files if f.suffix == ".mcap"]
    except MetadataError:
        return []


def _unclosed_file(path: Path) -> tuple[Path, str] | None:
    """(MCAP file, reason) if ``path`` is a bag never closed, else None."""
    if path.is_file():
        if path.suffix == ".mcap" and _starts_as_mcap(path) and not has_footer(path):
            return path, f"{path.name} has no MCAP footer"
        return None
    if (path / METADATA_FILE).is_file():
        for f in _metadata_files(path):
            if f.is_file() and _starts_as_mcap(f) and not has_footer(f):
                return f, (f"its MCAP file {f.name} has no footer (the file is truncated: the recorder was "
                           "killed or the disk filled before the bag was closed)")
        return None
    mcaps = sorted(path.glob("*.mcap"))
    if len(mcaps) == 1 and _starts_as_mcap(mcaps[0]) and not has_footer(mcaps[0]):
        return mcaps[0], f"the directory has no {METADATA_FILE} and {mcaps[0].name} has no MCAP footer"
    return None


#: what a ROS 1 bag file begins with
ROS1_MAGIC = b"#ROSBAG V"


def _is_ros1(path: Path) -> bool:
    try:
        with path.open("rb") as f:
            return f.read(len(ROS1_MAGIC)) == ROS1_MAGIC
    except OSError:
        return False


def _ros1_error(path: Path, bag: Path) -> BagReadError:
    return BagReadError(
        f"{path} is a ROS 1 bag{'' if bag == path else f' ({bag.name})'}, not a rosbag2 bag: convert it with `rosbags-convert --src {bag} "
        f"--dst {bag.with_suffix('')}_ros2` (rosbags, installed here) and give the converted directory")


def _storage_files(path: Path) -> list[Path]:
    """The storage files of a bag directory without metadata.yaml."""
    return sorted(p for p in path.iterdir() if p.suffix in (".mcap", ".db3") and p.is_file())


def _closed_target(path: Path) -> tuple[list[Path], BagMetadata | None]:
    """The storage files (and metadata) of ``path``; :class:`BagReadError` if it is not a bag."""
    if path.is_file():
        if path.suffix == ".bag" or _is_ros1(path):
            raise _ros1_error(path, path)
        if path.suffix not in (".mcap", ".db3"):
            raise BagReadError(
                f"{path} is not a rosbag2 bag: give a bag directory (with metadata.yaml), "
                "an .mcap or a .db3 file"
            )
        return [path], None
    if (path / METADATA_FILE).is_file():
        try:
            meta = read_metadata(path)
        except MetadataError as exc:
            raise BagReadError(f"{path} is not a readable rosbag2 bag: {exc}") from exc
        if meta.compression_mode and meta.compression_format != "zstd":
            raise BagReadError(f"{path}: compression {meta.compression_format or '(none named)'} per "
                               f"{meta.compression_mode} is not read (rosbag2 writes zstd)")
        stored = [f.with_suffix("") if meta.compression_mode == "file" else f for f in meta.files]
        if other := [f.name for f in stored if f.suffix not in (".mcap", ".db3")]:
            raise BagReadError(f"{path}: storage file(s) {', '.join(other)} ({meta.storage or 'unknown storage'}) "
                               "are neither MCAP nor SQLite 3: only those two storages are read")
        if not meta.files:
            raise BagReadError(f"{path} is not a readable rosbag2 bag: {meta.path} lists no storage file and "
                               "the directory holds none")
        return meta.files, meta
    if ros1 := sorted(path.glob("*.bag")):
        raise _ros1_error(path, ros1[0])
    files = _storage_files(path)
    if files:
        return files, None  # complete storage files without the rosbag2 wrapper: read as they are
    raise BagReadError(f"{path} is not a rosbag2 bag: the directory has no metadata.yaml and no .mcap or .db3 file")


def open_source(path: Path, store: Typestore, read_unclosed: bool | None = None) -> tuple[Any, UnclosedBag | None]:
    """Open the bag ``path``: (reader, None) if it is closed, (reader, what was read) if not.

    Args:
        store: types for bags without embedded definitions.
        read_unclosed: read a bag never closed (True), refuse it (False);
            None: read it inside :func:`reading_unclosed_bags`, else refuse.

    Raises:
        BagReadError: not a bag, not readable, or not closed and not to be read.
    """
    if not path.exists():
        raise BagReadError(f"{path} does not exist")
    collect = _READ_UNCLOSED.get()
    if read_unclosed is None:
        read_unclosed = collect is not None
    unclosed = _unclosed_file(path)
    if unclosed is not None:
        file, reason = unclosed
        if not read_unclosed:
            raise BagReadError(f"{path}: bag not closed (recorder killed?): {reason}; run "
                               f"`rehab bag recover {path}` to repair it")
        try:
            reader: Any = UnclosedMcapReader(file, store)
        except (McapScanError, OSError) as exc:
            raise BagReadError(f"{path} is not a readable rosbag2 bag: {exc}") from exc
        scan = reader.scan
        info = UnclosedBag(path, file, reason, scan.message_count, scan.start_ns, scan.end_ns, scan.unread_bytes)
        if collect is not None and all(u.path != path for u in collect):
            collect.append(info)
        return reader, info
    target = _closed_target(path)
    try:
        reader = BagFiles(target[0], store, target[1])
    except Exception as exc:  # noqa: BLE001 - rosbags raises many kinds for corrupt files
        raise BagReadError(f"{path} is not a readable rosbag2 bag: {explain(exc)}") from exc
    return reader, None
