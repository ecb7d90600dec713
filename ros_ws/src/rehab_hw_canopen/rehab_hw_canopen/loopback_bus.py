"""A CAN bus between processes of this host over TCP on 127.0.0.1 (a
python-can ``BusABC``), for emulated drives in a process of their own.

python-can's ``virtual`` bus lives in one process, and its ``udp_multicast``
bus joins a multicast group on the default network interface (its
membership reports leave the host) — so the project brings its own: the
first bus opened on a port also runs the hub there (a thread that relays
every frame to every other bus on the port, as a bus does), the others
connect to it. Nothing but 127.0.0.1 is ever bound or addressed. A frame is
16 bytes: arbitration id (bit 31: extended), length, flags (bit 0: remote
frame), two spare bytes, eight data bytes.

When the hub's process ends, every bus on the port stops receiving (the
notifier reports it): start the side that outlives the other first (the
drives, as real drives outlive a master).
"""
from __future__ import annotations

import contextlib
import queue
import socket
import struct
import threading
import time

import can

HOST = "127.0.0.1"
DEFAULT_PORT = 47402
FRAME = struct.Struct("<IBB2x8s")
EXTENDED = 0x80000000
REMOTE = 0x01


def _read_exact(sock: socket.socket, n: int) -> bytes | None:
    buf = b""
    while len(buf) < n:
        try:
            chunk = sock.recv(n - len(buf))
        except OSError:
            return None
        if not chunk:
            return None
        buf += chunk
    return buf


#: the hub's first byte to a new connection: it is registered
WELCOME = b"\x06"


class _Hub:
    """Relays every frame from one connection to all the others."""

    def __init__(self, server: socket.socket) -> None:
        self.server = server
        self.clients: list[socket.socket] = []
        self.lock = threading.Lock()
        threading.Thread(target=self._accept, name="loopback-can-hub", daemon=True).start()

    @classmethod
    def start_if_free(cls, port: int) -> _Hub | None:
        server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        try:
            server.bind((HOST, port))
        except OSError:
            server.close()
            return None
        server.listen(64)
        return cls(server)

    def _accept(self) -> None:
        while True:
            try:
                conn, _ = self.server.accept()
            except OSError:
                return
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            with self.lock:
                self.clients.append(conn)
            # registered: from now on every frame reaches it; the bus waits for this before it is open
            with contextlib.suppress(OSError):
                conn.sendall(WELCOME)
            threading.Thread(target=self._relay, args=(conn,), daemon=True).start()

    def _relay(self, conn: socket.socket) -> None:
        while (frame := _read_exact(conn, FRAME.size)) is not None:
            with self.lock:
                others = [c for c in self.clients if c is not conn]
            for other in others:
                with contextlib.suppress(OSError):
                    other.sendall(frame)
        with self.lock:
            if conn in self.clients:
                self.clients.remove(conn)
        conn.close()

    def close(self) -> None:
        self.server.close()
        with self.lock:
            clients, self.clients = self.clients, []
        for c in clients:
            with contextlib.suppress(OSError):
                c.shutdown(socket.SHUT_RDWR)
            c.close()


class LoopbackBus(can.BusABC):
    """A python-can bus on TCP 127.0.0.1:`channel` (a port number)."""

    def __init__(self, channel: int | str = DEFAULT_PORT, connect_timeout_s: float = 5.0, **kwargs: object) -> None:
        self.port = int(channel) if channel not in (None, "") else DEFAULT_PORT
        self._hub = _Hub.start_if_free(self.port)
        deadline = time.monotonic() + connect_timeout_s
        while True:
            try:
                self._sock = socket.create_connection((HOST, self.port), timeout=connect_timeout_s)
                break
            except OSError as exc:
                if time.monotonic() > deadline:
                    raise can.CanInitializationError(f"no loopback CAN hub on {HOST}:{self.port}: {exc}") from exc
                time.sleep(0.05)
        # open only once the hub has registered this connection (a frame sent before that would miss it)
        self._sock.settimeout(max(connect_timeout_s, 1.0))
        try:
            welcome = _read_exact(self._sock, len(WELCOME))
        except OSError as exc:
            welcome = None
            self._sock.close()
            raise can.CanInitializationError(f"loopback CAN hub on {HOST}:{self.port} did not answer: {exc}") from exc
        if welcome != WELCOME:
            self._sock.close()
            raise can.CanInitializationError(f"{HOST}:{self.port}: no loopback CAN hub answered "
                                             f"within {max(connect_timeout_s, 1.0):g} s")
        self._sock.settimeout(None)
        self._sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._rx: queue.Queue[can.Message | None] = queue.Queue()
        self._send_lock = threading.Lock()
        self._closed = False
        threading.Thread(target=self._reader, name=f"loopback-can-{self.port}", daemon=True).start()
        self.channel_info = f"loopback CAN {HOST}:{self.port}" + (" (hub)" if self._hub else "")
        super().__init__(channel=self.port, **kwargs)

    def _reader(self) -> None:
        while (frame := _read_exact(self._sock, FRAME.size)) is not None:
            can_id, dlc, flags, data = FRAME.unpack(frame)
            self._rx.put(can.Message(timestamp=time.time(), arbitration_id=can_id & 0x1FFFFFFF,
                                     is_extended_id=bool(can_id & EXTENDED), is_remote_frame=bool(flags & REMOTE),
                                     dlc=dlc, data=data[:dlc], channel=self.port))
        self._rx.put(None)                       # the connection is gone

    def send(self, msg: can.Message, timeout: float | None = None) -> None:  # noqa: ARG002
        if self._closed:
            raise can.CanOperationError("the loopback bus is shut down")
        can_id = msg.arbitration_id | (EXTENDED if msg.is_extended_id else 0)
        frame = FRAME.pack(can_id, msg.dlc, REMOTE if msg.is_remote_frame else 0, bytes(msg.data).ljust(8, b"\0"))
        try:
            with self._send_lock:
                self._sock.sendall(frame)
        except OSError as exc:
            raise can.CanOperationError(f"loopback CAN send failed: {exc}") from exc

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        try:
            msg = self._rx.get(timeout=timeout)
        except queue.Empty:
            return None, False
        if msg is None:
            self._rx.put(None)
            if self._closed:
                return None, False
            raise can.CanOperationError(f"the loopback CAN hub on port {self.port} is gone")
        return msg, False

    def shutdown(self) -> None:
        if self._closed:
            return
        self._closed = True
        with contextlib.suppress(OSError):
            self._sock.shutdown(socket.SHUT_RDWR)
        self._sock.close()
        if self._hub is not None:
            self._hub.close()
        super().shutdown()
