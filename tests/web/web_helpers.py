"""Helpers of the therapist's screen's tests (tests/web): a fake backend and an in-process server."""
from __future__ import annotations

import asyncio
import re
import subprocess
import time
from collections.abc import Iterator
from contextlib import asynccontextmanager, contextmanager
from pathlib import Path
from typing import Any

from rehab_hmi.web.app import Config, make_app
from rehab_hmi.web.live import LiveState
from rehab_hmi.web.security import Sessions, hash_password
from rehab_tools.web_process import wait_for_url, web_node_command

CSRF_RE = re.compile(r'name="csrf" value="([^"]+)"')


class FakeBackend:
    """What the app asks of the robot, recorded (the command and its requester); a plant whose e-stop latches
    (`plant_answers` False: a plant that does not confirm)."""

    def __init__(self) -> None:
        self.live = LiveState()
        self.commands: list[tuple[str, str]] = []
        self.started: list[tuple[str, Any]] = []
        self.refuse_next = ""
        self.plant_answers = True

    def graph(self) -> dict[str, Any]:
        return {"running": bool(self.started), "patient": self.started[-1][0] if self.started else None, "note": ""}

    async def start(self, prof, spec, user):
        if self.refuse_next:
            return False, self.refuse_next
        self.started.append((prof.patient_id, spec))
        return True, "accepted"

    async def command(self, what, requester):
        self.commands.append((what, requester))
        if what == "estop":
            if not self.plant_answers:
                return False, "the plant did not confirm the stop (no answer)"
            self.live.update(plant_state="ESTOP")
        elif what == "reset":
            self.live.update(plant_state="OK")
        return True, f"{what} done"

    urdf: str | None = None               # the robot description the 3D view gets (GET /api/robot)
    series_data: dict[str, Any] | None = None

    def series(self, session):
        return self.series_data

    def robot_description(self):
        return self.urdf


class ThreadedServer:
    """The app served on 127.0.0.1 (a free port) from an event loop in a thread, for a browser to open."""

    def __init__(self, app) -> None:
        import threading

        from aiohttp import web

        self.loop = asyncio.new_event_loop()
        self.runner = web.AppRunner(app)
        started = threading.Event()

        def run() -> None:
            asyncio.set_event_loop(self.loop)
            self.loop.run_until_complete(self.runner.setup())
            site = web.TCPSite(self.runner, "127.0.0.1", 0)
            self.loop.run_until_complete(site.start())
            self.url = f"http://127.0.0.1:{site._server.sockets[0].getsockname()[1]}"   # noqa: SLF001
            started.set()
            self.loop.run_forever()

        self.thread = threading.Thread(target=run, name="screen", daemon=True)
        self.thread.start()
        assert started.wait(30), "the server did not start"

    def close(self) -> None:
        asyncio.run_coroutine_threadsafe(self.runner.cleanup(), self.loop).result(30)
        self.loop.call_soon_threadsafe(self.loop.stop)
        self.thread.join(30)


@asynccontextmanager
async def served(tmp_path: Path, rules, password: str | None = None, clock=None, sessions=None, **cfg_kw):
    """The app on a :class:`FakeBackend` behind aiohttp's test server: (client, backend), the client's `origin`
    set. `password`: required (hashed); `clock`: sessions of a 60 s TTL and 10 min age on that clock;
    `cfg_kw`: more of the app's :class:`Config`."""
    from aiohttp.test_utils import TestClient, TestServer

    backend = FakeBackend()
    cfg = Config(db_path=str(tmp_path / "rehab.db"), rules=rules,
                 password_hash=hash_password(password) if password else None, **cfg_kw)
    if sessions is None and clock is not None:
        sessions = Sessions(ttl_s=60.0, max_age_s=600.0, clock=clock)
    client = TestClient(TestServer(make_app(backend, cfg, sessions)))
    await client.start_server()
    client.origin = str(client.make_url("")).rstrip("/")
    try:
        yield client, backend
    finally:
        await client.close()


def run(coro):
    return asyncio.run(coro)


def csrf_of(html: str) -> str:
    m = CSRF_RE.search(html)
    assert m, "no CSRF token on the page"
    return m.group(1)


@contextmanager
def web_node(tmp: Path, *params: str) -> Iterator[tuple[str, Path]]:
    """The web executable as a real process, each of `params` (``name:=value``) a ROS parameter: its address
    once it serves (asserted, the log shown otherwise) and its log; terminated on leaving."""
    log = tmp / f"web_{time.monotonic_ns()}.log"
    with open(log, "w") as f:
        proc = subprocess.Popen(web_node_command(*params), stdout=f, stderr=subprocess.STDOUT)
    try:
        url = wait_for_url(log, proc)
        assert url, log.read_text()
        yield url, log
    finally:
        proc.terminate()
        proc.wait(30)
