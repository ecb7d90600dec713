"""The screen's second safety pass (issue 19), over real HTTP against the running aiohttp server on a fake
backend: the e-stop works from any page for as long as it is open (a live page keeps its session; a stop
that cannot be authenticated is still sent and recorded as unidentified; the answer says whether the plant
confirmed), the login's `next` is a same-origin path only, the Host header names this server, the live
channel needs the CSRF token and ends with its session, sessions are purged and bounded, login names are
cleaned, and every answer carries its headers."""
from __future__ import annotations

import asyncio
import logging

import pytest
from aiohttp import WSMsgType
from web_helpers import csrf_of, run, served

from rehab_hmi.web.app import WS_SESSION_ENDED
from rehab_hmi.web.security import Sessions

PATIENT = {"patient_id": "H1", "age_years": "40", "height_m": "1.75", "mass_kg": "70", "muscle_tone": "0",
           "side": "right"}
#: generous: a frame of the live channel, or its close, arrives well within this on a loaded machine
WS_TIMEOUT_S = 10.0


async def login(client, user="t1", password="pw"):
    r = await client.post("/login", data={"user": user, "password": password}, headers={"Origin": client.origin},
                          allow_redirects=False)
    assert r.status == 302, await r.text()
    r = await client.get("/live")
    return csrf_of(await r.text())


async def estop(client, csrf=None, origin=None, **kw):
    headers = {"Origin": origin or client.origin, "X-CSRF-Token": csrf or "none"}
    r = await client.post("/api/estop", headers=headers, **kw)
    return r.status, await r.json()


async def closed_within(ws, timeout_s=WS_TIMEOUT_S):
    """The close frame's code, reading past data frames, or None if none came in time."""
    loop = asyncio.get_running_loop()
    t_end = loop.time() + timeout_s
    while loop.time() < t_end:
        try:
            msg = await asyncio.wait_for(ws.receive(), t_end - loop.time())
        except TimeoutError:
            return None
        if msg.type in (WSMsgType.CLOSE, WSMsgType.CLOSED, WSMsgType.CLOSING):
            return ws.close_code
    return None


def test_a_live_page_keeps_its_session_and_its_stop(tmp_path, rules):
    now = [0.0]

    async def go():
        async with served(tmp_path, rules, password="pw", clock=lambda: now[0]) as (client, backend):
            csrf = await login(client)
            ws = await client.ws_connect(f"/ws?csrf={csrf}", headers={"Origin": client.origin})
            assert (await ws.receive_json())["type"] == "history"
            now[0] = 10 * 60.0 - 1                   # ten idle TTLs, the page open all along (max age 600 s)
            status, j = await estop(client, csrf)
            assert status == 200 and j["confirmed"] and j["identified"], j
            assert backend.commands[-1] == ("estop", "therapist:t1")
            await ws.close()
            now[0] += 61.0                           # the page gone, the session idles out
            r = await client.post("/api/reset", headers={"Origin": client.origin, "X-CSRF-Token": csrf})
            assert r.status == 401
    run(go())


def test_a_stop_that_cannot_be_authenticated_is_still_sent_and_recorded(tmp_path, rules):
    now = [0.0]

    async def go():
        async with served(tmp_path, rules, password="pw", clock=lambda: now[0]) as (client, backend):
            csrf = await login(client)
            now[0] = 61.0                            # the idle TTL passed, no live page
            status, j = await estop(client, csrf)
            assert status == 200 and j["confirmed"] and not j["identified"]
            assert "not identified" in j["message"] and "expired" in j["message"]
            assert backend.commands[-1][1].startswith("unidentified:127.0.0.1 (no session")
            for kw in ({"csrf": "guess"}, {"origin": "http://evil.example"}):
                csrf = await login(client)
                status, j = await estop(client, **kw)
                assert status == 200 and j["confirmed"] and not j["identified"], (kw, j)
            r = await client.post("/api/estop", data={"csrf": "x"}, headers={"Origin": client.origin})
            assert r.status == 200 and "not identified" in await r.text()      # the form post without script
            assert [c for c, _ in backend.commands] == ["estop"] * 4
            assert all(who.startswith("unidentified:") for _, who in backend.commands)
            backend.plant_answers = False            # the button says plainly when the plant did not confirm
            status, j = await estop(client, csrf_of(await (await client.get("/live")).text()))
            assert status == 503 and not j["confirmed"] and "did not confirm" in j["message"]
    run(go())


@pytest.mark.parametrize("nxt", ["/%09/evil.example/phish", "//evil.example/x", "/%5Cevil.example",
                                 "https://evil.example/", "/%0A/evil.example", "javascript:alert(1)", "%2F%2Fevil"])
def test_after_the_login_only_a_path_of_this_server(tmp_path, rules, nxt):
    async def go():
        async with served(tmp_path, rules, password="pw") as (client, _b):
            r = await client.get(f"/login?next={nxt}")
            html = await r.text()
            start = html.index('name="next" value="') + len('name="next" value="')
            given = html[start:html.index('"', start)]
            r = await client.post("/login", data={"password": "pw", "next": given},
                                  headers={"Origin": client.origin}, allow_redirects=False)
            assert r.status == 302 and r.headers["Location"] == "/patients", (nxt, given, r.headers["Location"])
            r = await client.post("/login", data={"password": "pw", "next": "/results?patient=P1"},
                                  headers={"Origin": client.origin}, allow_redirects=False)
            assert r.headers["Location"] == "/results?patient=P1"
    run(go())


def test_the_host_header_must_name_this_server(tmp_path, rules):
    async def go():
        async with served(tmp_path, rules, allowed_hosts=("screen.clinic",)) as (client, _b):
            port = client.port
            evil = f"attacker.example:{port}"
            r = await client.get("/patients", headers={"Host": evil})
            assert r.status == 421 and "H1" not in await r.text()
            r = await client.post("/patients", data=PATIENT | {"csrf": "x"},
                                  headers={"Host": evil, "Origin": f"http://{evil}"})
            assert r.status == 421
            assert (await client.get("/api/status", headers={"Host": evil})).status == 421
            for host in (f"localhost:{port}", f"127.0.0.1:{port}", f"screen.clinic:{port}"):
                r = await client.get("/patients", headers={"Host": host})
                assert r.status == 200, host
                csrf = csrf_of(await r.text())
                r = await client.post("/patients", data=PATIENT | {"csrf": csrf, "patient_id": f"H{port % 7}x"},
                                      headers={"Host": host, "Origin": f"http://{host}"}, allow_redirects=False)
                assert r.status in (302, 422), host      # accepted (422: the same id again)
    run(go())


def test_the_live_channel_needs_its_token_and_ends_with_its_session(tmp_path, rules):
    now = [0.0]

    async def go():
        async with served(tmp_path, rules, password="pw", clock=lambda: now[0]) as (client, backend):
            csrf = await login(client)
            for path in ("/ws", "/ws?csrf=guess"):
                assert (await client.get(path, headers={"Origin": client.origin})).status == 403
            ws = await client.ws_connect(f"/ws?csrf={csrf}", headers={"Origin": client.origin})
            assert (await ws.receive_json())["type"] == "history"
            backend.live.update(t=1.0, plant_state="OK")
            r = await client.post("/logout", data={"csrf": csrf}, headers={"Origin": client.origin},
                                  allow_redirects=False)
            assert r.status == 302
            assert await closed_within(ws) == WS_SESSION_ENDED
            csrf = await login(client)
            ws = await client.ws_connect(f"/ws?csrf={csrf}", headers={"Origin": client.origin})
            assert (await ws.receive_json())["type"] == "history"
            now[0] = 601.0                            # past the maximum age: open pages do not outlive it
            backend.live.update(t=2.0, plant_state="OK")
            assert await closed_within(ws) == WS_SESSION_ENDED
            status, j = await estop(client, csrf)     # the stop still goes
            assert status == 200 and j["confirmed"] and not j["identified"]
    run(go())


def test_sessions_are_purged_and_bounded(tmp_path, rules):
    now = [0.0]
    sessions = Sessions(ttl_s=60.0, clock=lambda: now[0], max_sessions=50)

    async def go():
        async with served(tmp_path, rules, sessions=sessions) as (client, _b):
            for _ in range(300):                      # cookie-less requests: each opens a session (no password)
                client.session.cookie_jar.clear()
                assert (await client.get("/api/status")).status == 200
            assert len(sessions) <= 50
            now[0] = 61.0
            client.session.cookie_jar.clear()
            await client.get("/api/status")
            assert len(sessions) == 1                 # the expired ones purged
    run(go())


def test_a_login_name_is_bounded_cleaned_and_logged_escaped(tmp_path, rules, caplog):
    forged = "t1\nWARNING estop by admin: ok\u202e" + "x" * 200

    async def go():
        async with served(tmp_path, rules, password="pw") as (client, backend):
            r = await client.post("/login", data={"user": forged, "password": "wrong"},
                                  headers={"Origin": client.origin})
            assert r.status == 401
            csrf = await login(client, user=forged)
            html = await (await client.get("/live")).text()
            assert "\u202e" not in html and "t1 WARNING estop by admin" in html
            await estop(client, csrf)
            who = backend.commands[-1][1]
            assert who.startswith("therapist:t1 WARNING") and "\n" not in who and len(who) <= len("therapist:") + 32

    with caplog.at_level(logging.WARNING, logger="rehab_hmi.web"):
        run(go())
    lines = [r.getMessage() for r in caplog.records if r.name == "rehab_hmi.web"]
    assert any("wrong password for" in m for m in lines)
    assert all("\n" not in m and "\u202e" not in m for m in lines), lines


def test_every_answer_has_its_headers_and_the_origin_scheme_counts(tmp_path, rules):
    async def go():
        async with served(tmp_path, rules) as (client, _b):
            for path in ("/patients", "/static/app.js", "/api/status", "/login"):
                r = await client.get(path)
                assert r.headers.get("X-Content-Type-Options") == "nosniff", path
                assert "Strict-Transport-Security" not in r.headers          # plain http
            r = await client.get("/api/status")
            assert r.headers["Cache-Control"] == "no-store"
            csrf = csrf_of(await (await client.get("/patients")).text())
            https = client.origin.replace("http://", "https://")
            r = await client.post("/patients", data=PATIENT | {"csrf": csrf}, headers={"Origin": https})
            assert r.status == 403                    # the right host, the wrong scheme
    run(go())


def test_a_number_the_form_cannot_hold_is_a_message_not_an_error_page(tmp_path, rules):
    async def go():
        async with served(tmp_path, rules) as (client, backend):
            csrf = csrf_of(await (await client.get("/patients")).text())
            r = await client.post("/patients", data=PATIENT | {"csrf": csrf}, headers={"Origin": client.origin},
                                  allow_redirects=False)
            assert r.status == 302
            form = {"patient": "H1", "exercise": "passive", "movement": "knee_flexion", "csrf": csrf}
            for key, value in (("repetitions", "1" + "0" * 309), ("speed_deg_s", "1e-300"), ("repetitions", "0"),
                               ("speed_deg_s", "0"), ("repetitions", "٣")):
                r = await client.post("/session/new", data=form | {key: value}, headers={"Origin": client.origin})
                assert r.status == 422, (key, value, r.status)
            assert not backend.started
    run(go())
