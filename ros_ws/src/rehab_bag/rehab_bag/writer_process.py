"""The bag written off the loop: a writer process of its own (no rclpy).

The recorder hands each message's CDR to :class:`BagWriterProcess`, which
only appends it to a queue; a sender thread frames what has gathered
(a few bytes of header per message) and writes it in bulk to the pipe of
a child process (``python -m rehab_bag.writer_process``), which
canonicalises, stamps and writes the messages with
:class:`~rehab_bag.writer.SessionBagWriter`: MCAP chunks, the summary, the
metadata. Recording then costs the loop's process an append per message and
a share of the framing, not the ~20-50 µs of Python per message the writer
needs (on a 2-core machine the writer's own CPU runs beside the loop).

Loss: the child writes every complete chunk as it closes it; killed, it
loses at most the chunk being filled. If the recorder's process dies
instead (its pipe closes without the close command), the child writes what
it was sent, adds an ERROR on /diagnostics saying the session ended in a
crash, and closes the bag properly.

Pipe frames: ``<u8 kind><u32 length><payload>``; ADD = JSON
``{topic, msgtype, qos, latched, stamped}`` (topic index = order of the
ADDs), MSG = ``<u16 topic index>`` + CDR, CLOSE = empty.
"""
from __future__ import annotations

import json
import os
import select
import struct
import subprocess
import sys
import threading
from collections import deque
from pathlib import Path
from typing import Any

ADD, MSG, CLOSE = 1, 2, 3
_HEAD = struct.Struct("<BI")
_INDEX = struct.Struct("<H")


class BagWriterProcess:
    """The recorder's side: a queue, a sender thread, the child process."""

    def __init__(self, path: Path, chunk_s: float) -> None:
        self.path = Path(path)
        self.proc = subprocess.Popen([sys.executable, "-m", "rehab_bag.writer_process", str(self.path), str(chunk_s)],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=None,
                                     start_new_session=False)
        first = self.proc.stdout.readline().decode().strip()
        if first != "ready":
            self.proc.wait(timeout=10)
            kind, _, message = first.partition(": ")
            raise (FileExistsError if kind == "FileExistsError" else ValueError)(message or "bag writer failed")
        self.fd = self.proc.stdin.fileno()
        self.index: dict[str, int] = {}
        self.queue: deque[Any] = deque()
        self.counts: dict[str, int] = {}
        self.sent = 0
        self.lost = 0                        # messages the child could not be handed (it died)
        self._wake = threading.Event()
        self._running = True
        self._closed = False
        self._thread = threading.Thread(target=self._send_loop, name="bag sender", daemon=True)
        self._thread.start()

    # ------------------------------------------------------------ the recorder's calls
    def add_topic(self, topic: str, msgtype: str, qos: str, *, latched: bool, stamped: bool) -> None:
        self.index[topic] = len(self.index)
        payload = json.dumps({"topic": topic, "msgtype": msgtype, "qos": qos, "latched": latched,
                              "stamped": stamped}).encode()
        self.queue.append(_HEAD.pack(ADD, len(payload)) + payload)

    def write(self, topic: str, data: bytes) -> None:
        """Hand one message over (an append; never blocks)."""
        self.queue.append((self.index[topic], data))

    @property
    def closed(self) -> bool:
        return self._closed

    @property
    def pending(self) -> int:
        return len(self.queue)

    def close(self) -> None:
        """Send what is queued, then close the bag; the child's counts."""
        if self._closed:
            return
        self._running = False
        self._wake.set()
        self._thread.join(timeout=60)
        try:
            self._write_all(_HEAD.pack(CLOSE, 0))
            self.proc.stdin.close()
        except OSError:
            pass
        out = self.proc.stdout.read()          # until the child has closed the bag and exits
        self.proc.wait(timeout=120)
        lines = out.decode(errors="replace").strip().splitlines()
        if lines:
            try:
                self.counts = json.loads(lines[-1]).get("counts", {})
            except ValueError:
                pass
        self._closed = True

    # ------------------------------------------------------------ the sender thread
    def _send_loop(self) -> None:
        q = self.queue
        head, index = _HEAD.pack, _INDEX.pack
        while self._running or q:
            if not q:
                self._wake.wait(0.002)
                self._wake.clear()
                continue
            parts: list[bytes] = []
            n = 0
            while q and n < 4096:
                item = q.popleft()
                if isinstance(item, bytes):
                    parts.append(item)
                else:
                    i, data = item
                    parts.append(head(MSG, len(data) + 2))
                    parts.append(index(i))
                    parts.append(data)
                    n += 1
            try:
                self._write_all(b"".join(parts))
                self.sent += n
            except OSError:          # the child died: what it was not handed is lost (counted)
                self.lost += n + len(q)
                q.clear()

    def _write_all(self, blob: bytes) -> None:
        view = memoryview(blob)
        while view:
            done = os.write(self.fd, view)
            view = view[done:]


# ---------------------------------------------------------------- the child
def _child(path: str, chunk_s: float) -> int:
    from rehab_bag.cdr_canonical import canonical_function
    from rehab_bag.recover import crash_note_message
    from rehab_bag.writer import SessionBagWriter, stamp_ns_from_cdr

    try:
        writer = SessionBagWriter(Path(path), chunk_s=chunk_s, chunk_wall_s=chunk_s)
    except (FileExistsError, OSError, ValueError) as exc:
        print(f"{type(exc).__name__}: {exc}", flush=True)
        return 2
    print("ready", flush=True)
    store = writer.typestore
    topics: list[tuple[str, Any, bool, bool]] = []      # (topic, canon, latched, stamped)
    last_stamp = 0
    fd = sys.stdin.buffer.fileno()
    buf = bytearray()
    closed_by_parent = False
    eof = False
    while not eof:
        ready, _, _ = select.select([fd], [], [], chunk_s / 2)
        if not ready:
            writer.flush_if_due()
            continue
        data = os.read(fd, 1 << 20)
        if not data:
            eof = True
        buf += data
        pos = 0
        while len(buf) - pos >= 5:
            kind, length = _HEAD.unpack_from(buf, pos)
            if len(buf) - pos - 5 < length:
                break
            body = bytes(buf[pos + 5:pos + 5 + length])
            pos += 5 + length
            if kind == MSG:
                (i,) = _INDEX.unpack_from(body, 0)
                topic, canon, latched, stamped = topics[i]
                cdr = body[2:]
                # stamped: at its stamp (0 included); else, or a latched message stamped 0: the latest seen
                stamp = stamp_ns_from_cdr(cdr) if stamped else None
                if stamp is None or (stamp == 0 and latched):
                    stamp = last_stamp
                else:
                    last_stamp = max(last_stamp, stamp)
                writer.write_raw(topic, stamp, canon(cdr))
            elif kind == ADD:
                d = json.loads(body)
                writer.add_topic(d["topic"], d["msgtype"], d["qos"])
                topics.append((d["topic"], canonical_function(store, d["msgtype"]), d["latched"], d["stamped"]))
            elif kind == CLOSE:
                closed_by_parent = True
                eof = True
                break
        del buf[:pos]
        writer.flush_if_due()
    if not closed_by_parent:
        text = "the recording process ended without closing the bag (it was killed or crashed)"
        if "/diagnostics" not in writer.topics:
            writer.add_topic("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray")
        writer.write("/diagnostics", last_stamp, crash_note_message(store, last_stamp, text))
    writer.close()
    print(json.dumps({"counts": writer.counts, "crashed": not closed_by_parent}), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(_child(sys.argv[1], float(sys.argv[2])))
