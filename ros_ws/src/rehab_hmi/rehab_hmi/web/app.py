"""The therapist's screen as an aiohttp application around a backend.

(Over 400 lines: one route table and its handlers, each short; the page
logic they call is in forms, pages, security and live.)

The backend is what reaches the robot (rehab_hmi.web_node's ROS bridge, or a
fake in the tests): it starts exercises, forwards the emergency stop, pause,
stop and reset, and holds the live state. Everything else — pages, forms,
the database, sessions, CSRF, the live channel's decimation — is here.

Routes: GET /patients, POST /patients, GET|POST /patients/{id}/edit,
GET|POST /session/new, GET /live, GET /results, GET /results/{id},
GET /api/results/{id}/series, POST /api/{estop,pause,stop,reset},
GET /api/status, GET /api/robot (the URDF), GET /ws (the live channel,
WebSocket), /login, /logout, /static (the page's own files), /vendor/uplot
(the charting library), /vendor/three, /vendor/three-jsm and
/vendor/urdf-loader (the 3D view's ES modules), installed from npm by
scripts/bootstrap; nothing comes from the internet.

The emergency stop (POST /api/estop) is never refused: a stop cannot harm,
so one that cannot be authenticated (no session, a wrong token, another
origin) is still sent, recorded as from an unidentified requester with the
reason; it passes through nothing else the server does (no body it does not
need, no database, no password check), and its answer says whether the
plant confirmed it.
"""
from __future__ import annotations

import asyncio
import json
import logging
from collections.abc import Awaitable, Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol
from urllib.parse import quote

from aiohttp import WSMsgType, web

from rehab_hmi.core.database import Database
from rehab_hmi.core.exercise_plan import ExerciseSpec
from rehab_hmi.core.profile import Profile
from rehab_hmi.core.rules import EXERCISES, RuleBook
from rehab_hmi.web import pages
from rehab_hmi.web.forms import exercise_form, offer, patient_form, profile_values
from rehab_hmi.web.live import DISPLAY_HZ, Decimator, LiveState
from rehab_hmi.web.security import (
    DEFAULT_USER,
    LOGIN_BUSY,
    LOGIN_WRONG,
    HostCheck,
    LoginThrottle,
    Session,
    Sessions,
    clean_user,
    csrf_ok,
    escaped,
    safe_next,
    same_origin,
    verify_password,
)

STATIC = Path(__file__).resolve().parent / "static"
COOKIE = "rehab_session"
COMMANDS = ("estop", "pause", "stop", "reset")
#: the 3D view's libraries: URL prefix -> directory under node_modules (pages.IMPORTMAP names them)
VENDOR_MODULES = (("/vendor/three", "three/build"), ("/vendor/three-jsm", "three/examples/jsm"),
                  ("/vendor/urdf-loader", "urdf-loader/src"))
ESTOP_PATH = "/api/estop"
#: the WebSocket's close code when its session ends (logout, expiry): the page stops reconnecting
WS_SESSION_ENDED = 4001
BACKEND = web.AppKey("backend", object)
CFG = web.AppKey("cfg", object)
SESSIONS = web.AppKey("sessions", Sessions)
DECIMATOR = web.AppKey("decimator", Decimator)
SOCKETS = web.AppKey("sockets", dict)          # live page's WebSocket -> its session
BROADCAST = web.AppKey("broadcast", asyncio.Task)
HOSTS = web.AppKey("hosts", HostCheck)
THROTTLE = web.AppKey("throttle", LoginThrottle)
HASHER = web.AppKey("hasher", ThreadPoolExecutor)
SESSION = web.RequestKey("session", Session)
#: the screen offers what it can run on the simulated robot (replay and reactive need a stored teaching: CLI)
WEB_EXERCISES = tuple(x for x in EXERCISES if x not in ("replay", "reactive"))
log = logging.getLogger("rehab_hmi.web")


class Backend(Protocol):
    live: LiveState

    def graph(self) -> dict[str, Any]: ...

    async def start(self, prof: Profile, spec: ExerciseSpec, user: str) -> tuple[bool, str]: ...

    async def command(self, what: str, requester: str) -> tuple[bool, str]: ...   # estop: ok = plant confirmed

    def series(self, session: dict[str, Any]) -> dict[str, Any] | None: ...

    def robot_description(self) -> str | None: ...     # the URDF the plant publishes, once it has


@dataclass
class Config:
    db_path: str
    rules: RuleBook
    password_hash: str | None = None       # None: no login (only on loopback; see security.require_password_for)
    session_ttl_s: float = 900.0
    display_hz: float = DISPLAY_HZ
    vendor_dir: Path | None = None          # node_modules/uplot/dist
    modules_dir: Path | None = None         # node_modules: three (build, examples/jsm) and urdf-loader (src)
    host: str = "127.0.0.1"                 # the bound address (the Host check accepts it)
    allowed_hosts: tuple[str, ...] = ()     # further names the Host header may carry
    login_backoff_s: float = 1.0            # a wrong password's answer waits this, doubled per failure


def make_app(backend: Backend, cfg: Config, sessions: Sessions | None = None) -> web.Application:
    sessions = Sessions(cfg.session_ttl_s) if sessions is None else sessions
    app = web.Application(middlewares=[_security(cfg, sessions)])
    app[BACKEND], app[CFG], app[SESSIONS] = backend, cfg, sessions
    app[DECIMATOR] = Decimator(backend.live, cfg.display_hz)
    app[SOCKETS] = {}
    app[HOSTS] = HostCheck(cfg.host, cfg.allowed_hosts)
    app[THROTTLE] = LoginThrottle(base_s=cfg.login_backoff_s)
    app[HASHER] = ThreadPoolExecutor(max_workers=1, thread_name_prefix="password-check")   # one scrypt at a time
    r = app.router
    r.add_get("/", home)
    r.add_get("/login", login_get)
    r.add_post("/login", login_post)
    r.add_post("/logout", logout)
    r.add_get("/patients", patients_get)
    r.add_post("/patients", patients_post)
    r.add_get("/patients/{pid}/edit", edit_get)
    r.add_post("/patients/{pid}/edit", edit_post)
    r.add_get("/session/new", new_session_get)
    r.add_post("/session/new", new_session_post)
    r.add_get("/live", live_get)
    r.add_get("/results", results_get)
    r.add_get("/results/{sid}", result_get)
    r.add_get("/api/results/{sid}/series", series_get)
    r.add_get("/api/status", status_get)
    r.add_post(ESTOP_PATH, estop)
    for what in COMMANDS[1:]:
        r.add_post(f"/api/{what}", _command_handler(what))
    r.add_get("/ws", live_socket)
    r.add_static("/static", STATIC)
    if cfg.vendor_dir is not None and Path(cfg.vendor_dir).is_dir():
        r.add_static("/vendor/uplot", cfg.vendor_dir)
    for prefix, sub in VENDOR_MODULES:
        if cfg.modules_dir is not None and (Path(cfg.modules_dir) / sub).is_dir():
            r.add_static(prefix, Path(cfg.modules_dir) / sub)
    r.add_get("/api/robot", robot_get)
    app.on_startup.append(_start_broadcast)
    app.on_shutdown.append(_stop_broadcast)
    app.on_cleanup.append(_stop_hasher)
    app.on_response_prepare.append(_headers)
    return app


async def home(_request: web.Request) -> web.Response:
    raise web.HTTPFound("/patients")


# ------------------------------------------------------------------ security
PUBLIC = ("/login", "/static/", "/vendor/")


def _security(cfg: Config, sessions: Sessions):
    @web.middleware
    async def middleware(request: web.Request, handler):
        path = request.path
        if path == ESTOP_PATH:              # never refused: the handler identifies who it can
            return await handler(request)
        if not request.app[HOSTS](request.host):
            raise web.HTTPMisdirectedRequest(text=f"this server does not answer to the host {request.host!r} "
                                                  "(allowed_hosts)")
        public = any(path == p or (p.endswith("/") and path.startswith(p)) for p in PUBLIC)
        sess = sessions.get(request.cookies.get(COOKIE))
        fresh = None
        if sess is None and cfg.password_hash is None and not public:
            sess = fresh = sessions.open(DEFAULT_USER)     # loopback without a password: no login
        if not public and sess is None:
            if request.method == "GET" and not path.startswith(("/api/", "/ws")):
                raise web.HTTPFound(f"/login?next={quote(path, safe='/')}")
            raise web.HTTPUnauthorized(text="log in first (the session is missing or expired)")
        if request.method not in ("GET", "HEAD", "OPTIONS"):
            if not _from_this_page(request):
                raise web.HTTPForbidden(text="cross-site request refused (Origin is not this server)")
            if not public and not csrf_ok(sess, await _token(request)):
                raise web.HTTPForbidden(text="cross-site request refused (missing or wrong CSRF token)")
        elif path == "/ws" and not (same_origin(request.headers.get("Origin"), None, request.host, request.scheme)
                                    and csrf_ok(sess, request.query.get("csrf"))):
            raise web.HTTPForbidden(text="cross-site WebSocket refused (Origin or CSRF token)")
        request[SESSION] = sess
        try:
            resp = await handler(request)
        except web.HTTPException as exc:     # a redirect keeps the new session too
            if fresh is not None:
                _set_cookie(exc, fresh, request.secure)
            raise
        if fresh is not None:
            _set_cookie(resp, fresh, request.secure)
        return resp

    return middleware


def _from_this_page(request: web.Request) -> bool:
    return same_origin(request.headers.get("Origin"), request.headers.get("Referer"), request.host, request.scheme)


async def _token(request: web.Request) -> str | None:
    token = request.headers.get("X-CSRF-Token")
    if token is None and request.content_type in ("application/x-www-form-urlencoded", "multipart/form-data"):
        token = (await request.post()).get("csrf")
    return None if token is None else str(token)


async def _headers(request: web.Request, response: web.StreamResponse) -> None:
    """Every answer: no content sniffing; the API's JSON never cached; HSTS under TLS."""
    response.headers.setdefault("X-Content-Type-Options", "nosniff")
    if request.path.startswith("/api/") or response.content_type == "application/json":
        response.headers["Cache-Control"] = "no-store"
    if request.secure:
        response.headers.setdefault("Strict-Transport-Security", "max-age=31536000")


async def _stop_hasher(app: web.Application) -> None:
    app[HASHER].shutdown(wait=False, cancel_futures=True)


def _set_cookie(resp: web.StreamResponse, s: Session, secure: bool = False) -> None:
    resp.set_cookie(COOKIE, s.sid, httponly=True, samesite="Strict", path="/", secure=secure)


def _page(text: str, status: int = 200) -> web.Response:
    return web.Response(text=text, content_type="text/html", status=status,
                        headers={"Content-Security-Policy": "default-src 'self'; style-src 'self' 'unsafe-inline'; "
                                                            f"script-src 'self' {pages.IMPORTMAP_CSP}",
                                 "X-Frame-Options": "DENY", "Cache-Control": "no-store"})


def _who(request: web.Request) -> tuple[str, str]:
    s: Session = request[SESSION]
    return s.csrf, s.user


async def login_get(request: web.Request) -> web.Response:
    return _page(pages.login_page(next_url=safe_next(request.query.get("next"))))


async def login_post(request: web.Request) -> web.Response:
    cfg: Config = request.app[CFG]
    form = await request.post()
    nxt = safe_next(form.get("next"))
    user = clean_user(form.get("user"))
    if cfg.password_hash is not None:
        password = str(form.get("password") or "")
        loop = asyncio.get_running_loop()

        async def check() -> bool:      # scrypt off the event loop, one at a time
            return await loop.run_in_executor(request.app[HASHER], verify_password, password, cfg.password_hash)

        outcome = await request.app[THROTTLE].attempt(request.remote or "", check)
        if outcome == LOGIN_BUSY:
            wait = request.app[THROTTLE].delay_s(request.remote or "")
            return _page(pages.login_page(f"too many login attempts: wait {wait:.0f} s", nxt), status=429)
        if outcome == LOGIN_WRONG:
            log.warning("wrong password for %s from %s", escaped(user), escaped(request.remote or "?"))
            return _page(pages.login_page("wrong password", nxt), status=401)
    s = request.app[SESSIONS].open(user)
    resp = web.HTTPFound(nxt)
    _set_cookie(resp, s, request.secure)
    raise resp


async def logout(request: web.Request) -> web.Response:
    ended = request.app[SESSIONS].close(request.cookies.get(COOKIE))
    if ended is not None:
        await _close_pages(request.app, lambda s: s is ended, "logged out")
    resp = web.HTTPFound("/login")
    resp.del_cookie(COOKIE, path="/")
    raise resp


# ------------------------------------------------------------------ patients
def _db(request: web.Request) -> Database:
    return Database(request.app[CFG].db_path)


def _allowed_by_tone(rules: RuleBook) -> dict[int, list[str]]:
    return {t: [x for x in rules.exercises_for_tone(t) if x in WEB_EXERCISES] for t in range(6)}


async def patients_get(request: web.Request, form=None, notice: str = "", status: int = 200) -> web.Response:
    csrf, user = _who(request)
    with _db(request) as db:
        rows = db.patients()
    rules = request.app[CFG].rules
    return _page(pages.patients_page(rows, form, csrf, user, notice or request.query.get("notice", ""),
                                     _allowed_by_tone(rules)), status)


async def patients_post(request: web.Request) -> web.Response:
    values = {k: str(v) for k, v in (await request.post()).items()}
    prof, form = patient_form(values, request.app[CFG].rules)
    if prof is not None:
        try:
            with _db(request) as db:
                db.add_patient(prof)
        except ValueError as exc:
            form.errors["patient_id"] = str(exc)
            prof = None
    if prof is None:
        return await patients_get(request, form, status=422)
    raise web.HTTPFound(f"/patients?notice=added+patient+{prof.patient_id}")


async def edit_get(request: web.Request) -> web.Response:
    from rehab_hmi.web.forms import FormResult

    pid = request.match_info["pid"]
    with _db(request) as db:
        p = db.patient(pid)
    if p is None:
        raise web.HTTPNotFound(text=f"unknown patient {pid}")
    csrf, user = _who(request)
    return _page(pages.edit_patient_page(pid, FormResult(profile_values(p)), csrf, user))


async def edit_post(request: web.Request) -> web.Response:
    pid = request.match_info["pid"]
    values = {k: str(v) for k, v in (await request.post()).items()}
    with _db(request) as db:
        if db.patient(pid) is None:
            raise web.HTTPNotFound(text=f"unknown patient {pid}")
        prof, form = patient_form(values, request.app[CFG].rules, patient_id=pid)
        if prof is not None:
            db.update_patient(prof)
    if prof is None:
        csrf, user = _who(request)
        return _page(pages.edit_patient_page(pid, form, csrf, user), status=422)
    raise web.HTTPFound(f"/patients?notice=saved+patient+{pid}")


# ------------------------------------------------------------------ sessions
async def new_session_get(request: web.Request, form=None, pid: str | None = None, status: int = 200) -> web.Response:
    csrf, user = _who(request)
    cfg: Config = request.app[CFG]
    pid = pid or request.query.get("patient") or request.app[BACKEND].graph().get("patient")
    with _db(request) as db:
        patients = [p for p, _c, _n in db.patients()]
        prof = db.patient(pid) if pid else None
    off = offer(cfg.rules, prof, WEB_EXERCISES) if prof else None
    if off is not None:
        for x in ("replay", "reactive"):
            off.refused.append((x, "any", "needs a stored teaching: run it from the CLI (rehab session start)"))
    return _page(pages.new_session_page(patients, prof, off, form, csrf, user, request.app[BACKEND].graph()),
                 status)


async def new_session_post(request: web.Request) -> web.Response:
    values = {k: str(v) for k, v in (await request.post()).items()}
    pid = values.get("patient", "")
    with _db(request) as db:
        prof = db.patient(pid)
    if prof is None:
        raise web.HTTPBadRequest(text=f"unknown patient {pid!r}")
    spec, form = exercise_form(values, request.app[CFG].rules, prof, WEB_EXERCISES)
    if spec is None:
        return await new_session_get(request, form, pid, status=422)
    ok, reason = await request.app[BACKEND].start(prof, spec, request[SESSION].user)
    if not ok:
        form.refusal = reason
        return await new_session_get(request, form, pid, status=422)
    raise web.HTTPFound("/live")


async def live_get(request: web.Request) -> web.Response:
    csrf, user = _who(request)
    return _page(pages.live_page(csrf, user, request.app[BACKEND].graph()))


def _command_handler(what: str) -> Callable[[web.Request], Awaitable[web.Response]]:
    async def handler(request: web.Request) -> web.Response:
        user = request[SESSION].user
        ok, message = await request.app[BACKEND].command(what, f"therapist:{user}")
        log.warning("%s by %s: %s %s", what, escaped(user), "ok" if ok else "failed", escaped(message))
        if request.headers.get("X-CSRF-Token") is None:     # a plain form post (no script): back to the page
            return _page(pages.layout(what, f'<p id="command-message">{pages.e(message)}</p>',
                                      csrf=request[SESSION].csrf, user=user), 200 if ok else 503)
        return web.json_response({"ok": ok, "message": message}, status=200 if ok else 503)

    return handler


def _identify(request: web.Request, token: str | None) -> tuple[Session | None, str]:
    """The session an emergency stop comes from, or None and why it cannot be told."""
    if not request.app[HOSTS](request.host):
        return None, f"host {request.host!r} is not this server"
    if not _from_this_page(request):
        return None, "not from a page of this server (Origin)"
    sess = request.app[SESSIONS].get(request.cookies.get(COOKIE))
    if sess is None:
        return None, "no session (logged out or expired)"
    if not csrf_ok(sess, token):
        return None, "wrong or missing CSRF token"
    return sess, ""


async def estop(request: web.Request) -> web.Response:
    """The emergency stop: always sent; the requester is the session's user, or recorded as unidentified."""
    token = request.headers.get("X-CSRF-Token")
    scripted = token is not None
    if token is None and request.content_type == "application/x-www-form-urlencoded" \
            and (request.content_length or 0) <= 4096:
        token = (await request.post()).get("csrf")
    sess, why = _identify(request, None if token is None else str(token))
    client = request.remote or "?"
    requester = f"therapist:{sess.user}" if sess else f"unidentified:{client} ({why})"
    ok, message = await request.app[BACKEND].command("estop", requester)
    if sess is None:
        message += f" — you were not identified ({why}): recorded as from an unidentified requester at {client}"
    log.warning("estop by %s: %s %s", escaped(requester), "confirmed" if ok else "NOT CONFIRMED", escaped(message))
    status = 200 if ok else 503
    if not scripted:        # a plain form post (no script): a page that says it
        return _page(pages.layout("estop", f'<p id="command-message">{pages.e(message)}</p>',
                                  csrf=sess.csrf if sess else None, user=sess.user if sess else None), status)
    return web.json_response({"ok": ok, "confirmed": ok, "identified": sess is not None, "message": message},
                             status=status)


async def robot_get(request: web.Request) -> web.Response:
    urdf = request.app[BACKEND].robot_description()
    if not urdf:
        return web.json_response({"note": "no robot description yet"}, status=404)
    return web.json_response({"urdf": urdf})


async def status_get(request: web.Request) -> web.Response:
    _v, values = request.app[BACKEND].live.snapshot()
    return web.json_response({"graph": request.app[BACKEND].graph(), "live": values}, dumps=_dumps)


# ------------------------------------------------------------------ results
async def results_get(request: web.Request) -> web.Response:
    csrf, user = _who(request)
    pid = request.query.get("patient") or None
    with _db(request) as db:
        patients = [p for p, _c, _n in db.patients()]
        rows = db.sessions(pid) if pid else []
    return _page(pages.results_page(patients, pid, rows, csrf, user))


def _session_or_404(request: web.Request) -> dict[str, Any]:
    try:
        sid = int(request.match_info["sid"])
    except ValueError:
        raise web.HTTPNotFound(text="no such session") from None
    with _db(request) as db:
        s = db.session(sid)
    if s is None:
        raise web.HTTPNotFound(text=f"no session {sid}")
    return s


async def result_get(request: web.Request) -> web.Response:
    csrf, user = _who(request)
    return _page(pages.session_result_page(_session_or_404(request), csrf, user))


async def series_get(request: web.Request) -> web.Response:
    s = _session_or_404(request)
    loop = asyncio.get_running_loop()
    data = await loop.run_in_executor(None, request.app[BACKEND].series, s)
    if data is None:
        return web.json_response({"note": "no bag data for this session"}, status=404)
    return web.json_response(data, dumps=_dumps)


# ------------------------------------------------------------------ live channel
def _dumps(obj: Any) -> str:
    return json.dumps(_clean(obj), default=float)


def _clean(obj: Any) -> Any:
    if isinstance(obj, float):
        return obj if obj == obj and abs(obj) != float("inf") else None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_clean(v) for v in obj]
    return obj


async def live_socket(request: web.Request) -> web.WebSocketResponse:
    """The live channel. While it is open its session does not expire when idle (the page's e-stop stays
    identified); it is closed when the session ends (logout, the maximum age)."""
    sess: Session = request[SESSION]
    ws = web.WebSocketResponse(heartbeat=10.0)
    await ws.prepare(request)
    dec: Decimator = request.app[DECIMATOR]
    sess.pages += 1
    request.app[SOCKETS][ws] = sess
    try:
        try:
            await ws.send_str(_dumps({"type": "history", "frames": list(dec.history)}))
        except (ConnectionError, RuntimeError):      # the page went before its history
            return ws
        async for msg in ws:
            if msg.type == WSMsgType.ERROR:
                break
    finally:
        request.app[SOCKETS].pop(ws, None)
        sess.pages -= 1
        sess.last_seen = request.app[SESSIONS].clock()      # idle from the moment the page went
    return ws


async def _close_pages(app: web.Application, which: Callable[[Session], bool], why: str) -> None:
    for ws, s in list(app[SOCKETS].items()):
        if which(s):
            app[SOCKETS].pop(ws, None)
            await ws.close(code=WS_SESSION_ENDED, message=why.encode())


async def _broadcast(app: web.Application) -> None:
    dec: Decimator = app[DECIMATOR]
    sessions: Sessions = app[SESSIONS]
    while True:
        await asyncio.sleep(dec.period_s / 4)
        if any(not sessions.alive(s) for s in app[SOCKETS].values()):
            await _close_pages(app, lambda s: not sessions.alive(s), "session ended")
        frame = dec.poll()
        if frame is None or not app[SOCKETS]:
            continue
        text = _dumps({"type": "frame", "frame": frame})
        for ws in list(app[SOCKETS]):
            try:
                await ws.send_str(text)
            except (ConnectionError, RuntimeError):
                app[SOCKETS].pop(ws, None)


async def _start_broadcast(app: web.Application) -> None:
    app[BROADCAST] = asyncio.get_running_loop().create_task(_broadcast(app))


async def _stop_broadcast(app: web.Application) -> None:
    app[BROADCAST].cancel()
    for ws in list(app[SOCKETS]):
        await ws.close()
