"""The bag written off the loop: a writer process of its own (no rclpy).

The recorder hands each message's CDR to :class:`BagWriterProcess`, which
only appends it to a queue; what has gathered is framed (a few bytes of
header per message) and written in bulk to the pipe of a child process (``python -m rehab_bag.writer_process``), which
canonicalises, stamps and writes the messages with
:class:`~rehab_bag.writer.SessionBagWriter`: MCAP chunks, the summary, the
metadata. Recording then costs the loop's process an append per message and
a share of the framing, not the ~20-50 µs of Python per message the writer
needs (on a 2-core machine the writer's own CPU runs beside the loop).

Who frames and writes: a sender thread of its own (``threaded``, the
recorder in a process of its own), or — in a managed loop — the loop's own
thread between two periods (:meth:`BagWriterProcess.pump`, non-blocking: a
full pipe keeps the rest for the next pump). A second Python thread that
wakes beside a 1 kHz loop takes the interpreter's lock from it for up to a
switch interval, which is what made realtime periods start late.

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
from collections.abc import Callable
from pathlib import Path
from typing import Any

ADD, MSG, CLOSE = 1, 2, 3
_HEAD = struct.Struct("<BI")
_INDEX = struct.Struct("<H")
_MSG_HEAD = struct.Struct("<BIH")     # a MSG frame's head and its topic index, packed at once


#: the most messages one pump frames: its cost stays a few tens of µs a period, and a queue that grew while the
#: writer lagged drains at eight times the default session's rate (~8 messages a period)
PUMP_MOST = 64
#: a pump sends nothing until this many messages are queued (drain() sends the rest)
PUMP_MIN = 32


class BagWriterProcess:
    """The recorder's side: a queue, a sender (thread or :meth:`pump`), the child process."""

    def __init__(self, path: Path, chunk_s: float, threaded: bool = True) -> None:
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
        self._held = memoryview(b"")          # pump: the part of a blob the pipe did not take yet
        self.threaded = threaded
        self._thread: threading.Thread | None = None
        if threaded:
            self._thread = threading.Thread(target=self._send_loop, name="bag sender", daemon=True)
            self._thread.start()
        else:
            os.set_blocking(self.fd, False)

    # ------------------------------------------------------------ the recorder's calls
    def add_topic(self, topic: str, msgtype: str, qos: str, *, latched: bool, stamped: bool) -> None:
        self.index[topic] = len(self.index)
        payload = json.dumps({"topic": topic, "msgtype": msgtype, "qos": qos, "latched": latched,
                              "stamped": stamped}).encode()
        self.queue.append(_HEAD.pack(ADD, len(payload)) + payload)

    def write(self, topic: str, data: bytes) -> None:
        """Hand one message over (an append; never blocks)."""
        self.queue.append((self.index[topic], data))

    def writer_for(self, topic: str, then: Callable[[], None]) -> Callable[[bytes], None]:
        """:meth:`write` for one added topic, then `then()`: what a 1 kHz
        topic's messages are handed over with (no lookup per message)."""
        append, i = self.queue.append, self.index[topic]

        def write(data: bytes) -> None:
            append((i, data))
            then()
        return write

    @property
    def closed(self) -> bool:
        return self._closed

    @property
    def pending(self) -> int:
        return len(self.queue) + (1 if self._held else 0)

    def pump(self) -> int:
        """Without a sender thread: once PUMP_MIN messages are queued, frame
        up to PUMP_MOST and hand the pipe what it takes now, never waiting
        (the rest stays for the next call). Returns the messages framed."""
        if self.threaded or self._closed or (not self._held and len(self.queue) < PUMP_MIN):
            return 0                 # a syscall and the child's wake-up per PUMP_MIN messages, not per period
        return self._send_some()

    def drain(self) -> int:
        """Without a sender thread, the loop stopped: as pump(), below PUMP_MIN too."""
        if self.threaded or self._closed:
            return 0
        return self._send_some()

    def _send_some(self) -> int:
        n = 0
        if not self._held and self.queue:
            blob, n = self._frame(self.queue, PUMP_MOST)
            self._held = memoryview(blob)
        while self._held:
            try:
                done = os.write(self.fd, self._held)
            except BlockingIOError:
                break
            except OSError:          # the child died: what it was not handed is lost (counted)
                self.lost += n + len(self.queue)
                self.queue.clear()
                self._held = memoryview(b"")
                return 0
            self._held = self._held[done:]
        self.sent += n
        return n

    def close(self) -> None:
        """Send what is queued, then close the bag; the child's counts."""
        if self._closed:
            return
        self._running = False
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout=60)
        try:
            if not self.threaded:
                os.set_blocking(self.fd, True)
                rest = bytes(self._held)
                self._held = memoryview(b"")
                while self.queue:
                    blob, n = self._frame(self.queue)
                    rest += blob
                    self.sent += n
                self._write_all(rest)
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
    @staticmethod
    def _frame(q: deque[Any], most: int = 4096) -> tuple[bytes, int]:
        """Up to `most` queued messages (and any ADDs among them) as one blob of frames."""
        head, pop = _MSG_HEAD.pack, q.popleft
        parts: list[bytes] = []
        add = parts.append
        n = 0
        while q and n < most:
            item = pop()
            if item.__class__ is bytes:
                add(item)
            else:
                i, data = item
                add(head(MSG, len(data) + 2, i))
                add(data)
                n += 1
        return b"".join(parts), n

    def _send_loop(self) -> None:
        q = self.queue
        while self._running or q:
            if not q:
                self._wake.wait(0.002)
                self._wake.clear()
                continue
            blob, n = self._frame(q)
            try:
                self._write_all(blob)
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
