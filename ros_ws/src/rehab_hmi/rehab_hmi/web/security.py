"""Security of the therapist's screen: hashed passwords, sessions that
expire, CSRF tokens, the same-origin and Host checks, login throttling.

- Passwords are stored as ``scrypt$N$r$p$salt$hash`` (hashlib.scrypt, a
  memory-hard key derivation; RFC 7914); never in clear. ``python -m
  rehab_hmi.web.security`` reads a password on stdin and prints its hash
  for the ``password_file``.
- A login opens a server-side session (a random 256-bit id in an HttpOnly,
  SameSite=Strict cookie) that expires after ``ttl_s`` without a request
  and after ``max_age_s`` in any case.
  A session with a live page connected (its WebSocket) does not expire
  while idle: a therapist who only watches keeps the page's emergency stop.
  Expired sessions are purged, and at most ``max_sessions`` are kept.
- Every state-changing request carries the session's CSRF token (a form
  field or the X-CSRF-Token header, compared in constant time), and its
  Origin (or Referer) must be the page's own scheme and host.
- The Host header must name this server (:class:`HostCheck`: loopback names,
  the bound address, the configured names), so a page of another site whose
  name resolves to this machine (DNS rebinding) reads nothing.
- A wrong password is answered after a delay that doubles per client
  (:class:`LoginThrottle`); the hash is computed off the event loop by the
  caller, one at a time.
- A login name is bounded and keeps letters, digits and `` ._@-`` only
  (:func:`clean_user`): it ends up in the log and in the plant's stop reason.
"""
from __future__ import annotations

import asyncio
import hashlib
import hmac
import ipaddress
import secrets
import sys
import time
import unicodedata
from collections import OrderedDict
from collections.abc import Awaitable, Callable, Iterable
from dataclasses import dataclass, field
from urllib.parse import urlsplit

SCRYPT_N, SCRYPT_R, SCRYPT_P = 2 ** 14, 8, 1


class SecurityError(ValueError):
    """A configuration that would leave the screen open (the message says why)."""


def hash_password(password: str, salt: bytes | None = None) -> str:
    if not password:
        raise SecurityError("an empty password is not a password")
    salt = salt or secrets.token_bytes(16)
    h = hashlib.scrypt(password.encode(), salt=salt, n=SCRYPT_N, r=SCRYPT_R, p=SCRYPT_P, dklen=32)
    return f"scrypt${SCRYPT_N}${SCRYPT_R}${SCRYPT_P}${salt.hex()}${h.hex()}"


def verify_password(password: str, stored: str) -> bool:
    try:
        kind, n, r, p, salt, want = stored.strip().split("$")
        if kind != "scrypt":
            return False
        got = hashlib.scrypt(password.encode(), salt=bytes.fromhex(salt), n=int(n), r=int(r), p=int(p),
                             dklen=len(bytes.fromhex(want)))
    except (ValueError, TypeError):
        return False
    return hmac.compare_digest(got.hex(), want)


def check_stored_hash(stored: str) -> None:
    """Refuse a password file that does not hold a hash of ours (a clear-text password, say)."""
    parts = stored.strip().split("$")
    if len(parts) != 6 or parts[0] != "scrypt":
        raise SecurityError("the password file must hold a hash from `python -m rehab_hmi.web.security` "
                            "(scrypt$N$r$p$salt$hash), not a password")


#: a login name's longest form (it is shown in the header and written into stop reasons)
USER_MAX_CHARS = 32
DEFAULT_USER = "therapist"
#: the host names a request may carry without configuration: this machine's own
LOOPBACK_NAMES = ("localhost", "127.0.0.1", "::1")
#: bind addresses that mean every interface
WILDCARD_HOSTS = ("0.0.0.0", "::", "")


def clean_user(raw: str | None) -> str:
    """A login name safe to show and to log: letters, digits, space and ``._@-`` kept (no control or format
    character, so no newline and no bidi override), whitespace collapsed, at most USER_MAX_CHARS."""
    kept = "".join(ch if unicodedata.category(ch)[0] in "LN" or ch in "._@-" else " " for ch in str(raw or ""))
    return " ".join(kept.split())[:USER_MAX_CHARS].strip() or DEFAULT_USER


def escaped(text: str) -> str:
    """Client-given text for a log line: one line, every control or non-ASCII character escaped."""
    return str(text).encode("unicode_escape").decode("ascii")


def safe_next(raw: str | None, default: str = "/patients") -> str:
    """Where to go after the login: a path of this server only. Anything a browser could read as another
    host (``//host``, ``/\\host``, a tab or newline it strips, a scheme) gives `default`."""
    nxt = str(raw or "")
    if (not nxt.startswith("/") or nxt[1:2] in ("/", "\\") or "\\" in nxt
            or any(not (0x21 <= ord(ch) <= 0x7E) for ch in nxt)):
        return default
    parts = urlsplit(nxt)
    return nxt if not parts.scheme and not parts.netloc else default


def host_name(host_header: str | None) -> str:
    """The name of a Host header without its port (IPv6 brackets removed), lower case; '' when malformed."""
    h = (host_header or "").strip().lower()
    if h.startswith("["):
        name, sep, rest = h[1:].partition("]")
        return name if sep and (not rest or (rest.startswith(":") and rest[1:].isascii() and rest[1:].isdigit())) else ""
    name, sep, port = h.partition(":")
    return name if ":" not in port and (not sep or (port.isascii() and port.isdigit())) else ""


class HostCheck:
    """Which Host headers name this server: the loopback names, the bound address, the names given
    (`allowed`), and, when bound to every interface, any IP address (an address cannot be rebound; a name
    can)."""

    def __init__(self, bound: str = "127.0.0.1", allowed: Iterable[str] = ()) -> None:
        self.any_ip = bound in WILDCARD_HOSTS
        names = {*LOOPBACK_NAMES, *(a.strip().lower().strip("[]") for a in allowed if a.strip())}
        if not self.any_ip:
            names.add(bound.lower().strip("[]"))
        self.names = frozenset(names)

    def __call__(self, host_header: str | None) -> bool:
        name = host_name(host_header)
        if not name:
            return False
        if name in self.names:
            return True
        if not self.any_ip:
            return False
        try:
            ipaddress.ip_address(name)
        except ValueError:
            return False
        return True


def is_loopback(host: str) -> bool:
    if host in ("localhost", ""):
        return host == "localhost"
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def require_password_for(host: str, password_hash: str | None) -> None:
    """Binding beyond this machine needs a configured password."""
    if not is_loopback(host) and not password_hash:
        raise SecurityError(f"binding to {host} (beyond this machine) needs a password: set password_file to a "
                            "file holding `python -m rehab_hmi.web.security`'s hash")


@dataclass
class Session:
    sid: str
    user: str
    csrf: str
    created: float
    last_seen: float
    pages: int = 0          # live pages connected (WebSockets): the session does not expire while idle


class Sessions:
    """Server-side login sessions that expire (idle `ttl_s` unless a live page is connected, absolute
    `max_age_s`); expired ones are purged, at most `max_sessions` kept (the least recently used without a
    page goes first)."""

    def __init__(self, ttl_s: float = 900.0, max_age_s: float = 8 * 3600.0,
                 clock: Callable[[], float] = time.monotonic, max_sessions: int = 1000) -> None:
        self.ttl_s, self.max_age_s, self.clock = float(ttl_s), float(max_age_s), clock
        self.max_sessions = int(max_sessions)
        self._by_id: dict[str, Session] = {}
        self._purged_at = -float("inf")

    def __len__(self) -> int:
        return len(self._by_id)

    def expired(self, s: Session, now: float | None = None) -> bool:
        now = self.clock() if now is None else now
        return now - s.created > self.max_age_s or (s.pages == 0 and now - s.last_seen > self.ttl_s)

    def alive(self, s: Session) -> bool:
        """`s` is still a valid session (not logged out, not expired)."""
        return self._by_id.get(s.sid) is s and not self.expired(s)

    def purge(self) -> int:
        """Drop every expired session; returns how many."""
        now = self.clock()
        self._purged_at = now
        dead = [sid for sid, s in self._by_id.items() if self.expired(s, now)]
        for sid in dead:
            del self._by_id[sid]
        return len(dead)

    def open(self, user: str) -> Session:
        now = self.clock()
        if len(self._by_id) >= self.max_sessions or now - self._purged_at > min(self.ttl_s, 60.0):
            self.purge()
        while len(self._by_id) >= self.max_sessions:
            idle = [s for s in self._by_id.values() if s.pages == 0] or list(self._by_id.values())
            del self._by_id[min(idle, key=lambda s: s.last_seen).sid]
        s = Session(secrets.token_urlsafe(32), user, secrets.token_urlsafe(32), now, now)
        self._by_id[s.sid] = s
        return s

    def get(self, sid: str | None) -> Session | None:
        """The live session of this id (its idle timer restarted), or None."""
        if not sid:
            return None
        s = self._by_id.get(sid)
        if s is None:
            return None
        now = self.clock()
        if self.expired(s, now):
            del self._by_id[sid]
            return None
        s.last_seen = now
        return s

    def close(self, sid: str | None) -> Session | None:
        return self._by_id.pop(sid or "", None)


@dataclass
class _Client:
    failures: int = 0
    pending: int = 0
    until: float = 0.0
    lock: asyncio.Lock = field(default_factory=asyncio.Lock)


LOGIN_OK, LOGIN_WRONG, LOGIN_BUSY = "ok", "wrong", "busy"


class LoginThrottle:
    """Per client (its address): one password check at a time; a wrong password is answered after a delay
    that doubles with each failure (`base_s`, 2 `base_s`, ... at most `max_s`), and the next check waits for
    it; a client with `max_pending` attempts waiting is refused at once. A right password resets it."""

    def __init__(self, base_s: float = 1.0, max_s: float = 30.0, max_pending: int = 4, max_clients: int = 4096,
                 clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], Awaitable[None]] = asyncio.sleep) -> None:
        self.base_s, self.max_s, self.max_pending = float(base_s), float(max_s), int(max_pending)
        self.max_clients, self.clock, self.sleep = int(max_clients), clock, sleep
        self._clients: OrderedDict[str, _Client] = OrderedDict()
        self.refused = 0        # attempts answered "busy" without a check

    def _client(self, key: str) -> _Client:
        c = self._clients.get(key)
        if c is None:
            while len(self._clients) >= self.max_clients:
                idle = next((k for k, v in self._clients.items() if v.pending == 0), None)
                if idle is None:
                    break
                del self._clients[idle]
            c = self._clients[key] = _Client()
        self._clients.move_to_end(key)
        return c

    def delay_s(self, key: str) -> float:
        """How long the client waits before its next check."""
        c = self._clients.get(key)
        return max(0.0, c.until - self.clock()) if c else 0.0

    async def attempt(self, key: str, verify: Callable[[], Awaitable[bool]]) -> str:
        """LOGIN_OK, LOGIN_WRONG (answered after the client's delay) or LOGIN_BUSY (not checked)."""
        c = self._client(key)
        if c.pending >= self.max_pending:
            self.refused += 1
            return LOGIN_BUSY
        c.pending += 1
        try:
            async with c.lock:
                wait = c.until - self.clock()
                if wait > 0:
                    await self.sleep(wait)
                if await verify():
                    c.failures, c.until = 0, 0.0
                    return LOGIN_OK
                c.failures += 1
                delay = min(self.max_s, self.base_s * 2.0 ** min(c.failures - 1, 30))
                c.until = self.clock() + delay
            await self.sleep(delay)
            return LOGIN_WRONG
        finally:
            c.pending -= 1


def csrf_ok(session: Session | None, token: str | None) -> bool:
    return session is not None and bool(token) and hmac.compare_digest(session.csrf, token)


def same_origin(origin: str | None, referer: str | None, host: str | None, scheme: str = "http") -> bool:
    """The request comes from a page of this server (Origin, else Referer, names this scheme and host)."""
    src = origin if origin and origin != "null" else referer
    if not src or not host:
        return False
    parts = urlsplit(src)
    return parts.scheme.lower() == scheme.lower() and parts.netloc.lower() == host.lower()


def main() -> int:
    """Read a password on stdin, print its hash (for the web node's password_file)."""
    pw = sys.stdin.readline().rstrip("\n")
    try:
        print(hash_password(pw))
    except SecurityError as exc:
        print(f"rehab_hmi.web.security: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
