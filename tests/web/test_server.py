"""The screen's server (rehab_hmi.web.app) on a fake backend: every form's bad input, requests without a
valid session when a password is set, forged cross-site requests, the e-stop from every page, the live
channel."""
from __future__ import annotations

import asyncio
import json

import pytest
from web_helpers import csrf_of, run, served

from rehab_hmi.web.app import COOKIE

PATIENT = {"patient_id": "W1", "age_years": "40", "height_m": "1.75", "mass_kg": "70", "muscle_tone": "0",
           "side": "right"}
PAGES = ("/patients", "/session/new?patient=W1", "/live", "/results?patient=W1", "/patients/W1/edit")


async def page(client, path):
    r = await client.get(path)
    return r, await r.text()


async def post(client, path, data, csrf, origin=None):
    return await client.post(path, data=data | {"csrf": csrf}, headers={"Origin": origin or client.origin},
                             allow_redirects=False)


async def with_patient(client):
    _r, html = await page(client, "/patients")
    csrf = csrf_of(html)
    r = await post(client, "/patients", PATIENT, csrf)
    assert r.status == 302
    return csrf


def test_patients_add_list_edit(tmp_path, rules):
    async def go():
        async with served(tmp_path, rules) as (client, _b):
            csrf = await with_patient(client)
            _r, html = await page(client, "/patients")
            assert 'data-patient="W1"' in html and "passive" in html
            r = await post(client, "/patients/W1/edit", PATIENT | {"mass_kg": "72.5", "name": "Ada"}, csrf)
            assert r.status == 302
            _r, html = await page(client, "/patients/W1/edit")
            assert 'value="72.5"' in html and 'value="Ada"' in html
            r = await post(client, "/patients", PATIENT, csrf)           # the same id again
            assert r.status == 422 and "exists already" in await r.text()
    run(go())


@pytest.mark.parametrize("key,value,says", [
    ("age_years", "old", "must be a number"), ("mass_kg", "140", "out of range"), ("muscle_tone", "9", "0..5"),
    ("height_m", "", "required"), ("patient_id", "no spaces", "letters"), ("side", "up", "left or right")])
def test_every_patient_form_error_is_shown_next_to_its_field(tmp_path, rules, key, value, says):
    async def go():
        async with served(tmp_path, rules) as (client, _b):
            _r, html = await page(client, "/patients")
            csrf = csrf_of(html)
            for path in ("/patients", None):
                if path is None:        # the same on the edit page
                    await post(client, "/patients", PATIENT, csrf)
                    if key == "patient_id":
                        continue
                    path = "/patients/W1/edit"
                r = await post(client, path, PATIENT | {key: value}, csrf)
                text = await r.text()
                assert r.status == 422
                start = text.index(f'id="f-{key}"')
                err = text.index(f'id="err-{key}"')
                assert 0 < err - start < 600 and says in text[err:err + 300]
    run(go())


@pytest.mark.parametrize("change,where,says", [
    ({"exercise": "isotonic", "level": "low"}, "refusal", "Table 1"),
    ({"rom_start_deg": "10", "rom_end_deg": "170"}, "refusal", "Table 2"),
    ({"speed_deg_s": "400"}, "refusal", "safety limit"),
    ({"repetitions": "two"}, "err-repetitions", "whole number"),
    ({"rom_start_deg": "10"}, "err-rom_end_deg", "both ROM angles"),
    ({"exercise": "replay"}, "err-exercise", "choose one of"),
    ({"movement": "elbow"}, "err-movement", "choose one of"),
])
def test_new_session_bad_input_and_refusals_are_shown(tmp_path, rules, change, where, says):
    async def go():
        async with served(tmp_path, rules) as (client, backend):
            csrf = await with_patient(client)
            form = {"patient": "W1", "exercise": "passive", "movement": "knee_flexion"} | change
            r = await post(client, "/session/new", form, csrf)
            text = await r.text()
            assert r.status == 422 and not backend.started
            i = text.index(f'id="{where}"')
            assert says in text[i:i + 400]
    run(go())


def test_the_new_session_page_offers_only_what_the_rules_allow(tmp_path, rules):
    async def go():
        async with served(tmp_path, rules) as (client, backend):
            csrf = await with_patient(client)                # muscle tone 0: passive only
            _r, html = await page(client, "/session/new?patient=W1")
            select = html[html.index('id="f-exercise"'):html.index("</select>", html.index('id="f-exercise"'))]
            assert '<option value="passive"' in select and "isotonic" not in select
            refused = html[html.index('id="refused-list"'):]
            assert "isotonic</b> on knee_flexion" in refused and "Table 1" in refused
            r = await post(client, "/session/new", {"patient": "W1", "exercise": "passive",
                                                     "movement": "knee_flexion", "repetitions": "1"}, csrf)
            assert r.status == 302 and r.headers["Location"] == "/live"
            assert backend.started[0][0] == "W1" and backend.started[0][1].exercise == "passive"
            backend.refuse_next = "an exercise is running"    # the hmi's own refusal is shown too
            r = await post(client, "/session/new", {"patient": "W1", "exercise": "passive",
                                                     "movement": "knee_flexion"}, csrf)
            assert r.status == 422 and "an exercise is running" in await r.text()
    run(go())


def test_a_password_makes_every_page_and_command_need_a_login(tmp_path, rules):
    async def go():
        async with served(tmp_path, rules, password="s3cret") as (client, backend):
            for path in PAGES:
                r = await client.get(path, allow_redirects=False)
                assert r.status == 302 and r.headers["Location"].startswith("/login")
            for path in ("/api/reset", "/api/pause", "/patients"):
                r = await client.post(path, data={}, headers={"Origin": client.origin}, allow_redirects=False)
                assert r.status == 401
            assert not backend.commands
            assert (await client.get("/api/status")).status == 401
            assert (await client.get("/ws")).status == 401
            r = await client.post("/login", data={"user": "t1", "password": "wrong"}, headers={"Origin": client.origin})
            assert r.status == 401 and "wrong password" in await r.text()
            r = await client.post("/login", data={"user": "t1", "password": "s3cret", "next": "/live"},
                                  headers={"Origin": client.origin}, allow_redirects=False)
            assert r.status == 302 and r.headers["Location"] == "/live"
            _r, html = await page(client, "/live")
            r = await client.post("/api/estop", headers={"Origin": client.origin, "X-CSRF-Token": csrf_of(html)})
            assert r.status == 200 and backend.commands == [("estop", "therapist:t1")]
            r = await client.post("/logout", data={"csrf": csrf_of(html)}, headers={"Origin": client.origin},
                                  allow_redirects=False)
            assert r.status == 302
            assert (await client.get("/live", allow_redirects=False)).status == 302
    run(go())


def test_an_expired_session_is_refused(tmp_path, rules):
    now = [0.0]

    async def go():
        async with served(tmp_path, rules, password="pw", clock=lambda: now[0]) as (client, backend):
            await client.post("/login", data={"password": "pw"}, headers={"Origin": client.origin})
            _r, html = await page(client, "/live")
            now[0] = 61.0                                    # the TTL is 60 s
            r = await client.post("/api/reset", headers={"Origin": client.origin, "X-CSRF-Token": csrf_of(html)})
            assert r.status == 401 and not backend.commands
    run(go())


def test_forged_cross_site_requests_are_refused(tmp_path, rules):
    async def go():
        async with served(tmp_path, rules) as (client, backend):
            csrf = await with_patient(client)
            evil = "http://evil.example"
            cases = [
                ("/patients", PATIENT | {"patient_id": "forgedOtherSite", "csrf": csrf}, {"Origin": evil}),     # other site
                ("/patients", PATIENT | {"patient_id": "forgedNoToken"}, {"Origin": client.origin}),         # no token
                ("/patients", PATIENT | {"patient_id": "forgedBadToken", "csrf": "guess"}, {"Origin": client.origin}),
                ("/api/reset", {}, {"Origin": evil, "X-CSRF-Token": csrf}),
                ("/api/reset", {}, {"Origin": client.origin, "X-CSRF-Token": "guess"}),
                ("/session/new", {"patient": "W1", "exercise": "passive", "csrf": csrf}, {}),      # no origin
            ]
            for path, data, headers in cases:
                r = await client.post(path, data=data, headers=headers, allow_redirects=False)
                assert r.status == 403, (path, headers)
                assert "cross-site" in await r.text()
            assert not backend.commands and not backend.started
            _r, html = await page(client, "/patients")
            # (ids long enough never to occur by chance in the page's random CSRF token)
            assert not any(f"forged{x}" in html for x in ("OtherSite", "NoToken", "BadToken"))
            r = await client.get("/ws", headers={"Origin": evil})
            assert r.status == 403
            # a forged login cannot plant a session either
            r = await client.post("/login", data={"password": ""}, headers={"Origin": evil})
            assert r.status == 403
    run(go())


def test_the_emergency_stop_is_on_every_page_and_works_from_each(tmp_path, rules):
    async def go():
        async with served(tmp_path, rules) as (client, backend):
            await with_patient(client)
            for path in PAGES:
                _r, html = await page(client, path)
                assert 'id="estop"' in html and 'action="/api/estop"' in html
                r = await client.post("/api/estop", headers={"Origin": client.origin, "X-CSRF-Token": csrf_of(html)})
                assert r.status == 200 and (await r.json())["ok"]
                # without script: the form itself posts
                r = await client.post("/api/estop", data={"csrf": csrf_of(html)}, headers={"Origin": client.origin})
                assert r.status == 200 and "estop done" in await r.text()
            assert [c for c, _u in backend.commands] == ["estop"] * (2 * len(PAGES))
            for what in ("pause", "stop", "reset"):
                r = await client.post(f"/api/{what}", headers={"Origin": client.origin, "X-CSRF-Token": csrf_of(html)})
                assert r.status == 200
            assert [c for c, _u in backend.commands][-3:] == ["pause", "stop", "reset"]
    run(go())


def test_the_live_channel_sends_history_then_decimated_frames(tmp_path, rules):
    async def go():
        async with served(tmp_path, rules) as (client, backend):
            await page(client, "/live")
            backend.live.update(t=0.0, joints=["knee_flexion"], q_deg=[10.0], plant_state="OK")
            await asyncio.sleep(0.1)
            _r, html = await page(client, "/live")
            ws = await client.ws_connect(f"/ws?csrf={csrf_of(html)}", headers={"Origin": client.origin})
            first = json.loads((await ws.receive()).data)
            assert first["type"] == "history" and first["frames"][-1]["q_deg"] == [10.0]

            async def feed():
                for k in range(1, 1001):          # a 1 kHz stream for 1 s
                    backend.live.update(t=k * 1e-3, q_deg=[10.0 + k * 1e-3], plant_state="OK")
                    await asyncio.sleep(1e-3)

            loop = asyncio.get_running_loop()
            t0 = loop.time()
            task = asyncio.create_task(feed())
            frames = []
            while not task.done():
                try:
                    msg = await asyncio.wait_for(ws.receive(), 0.5)
                except TimeoutError:
                    break
                frames.append(json.loads(msg.data)["frame"])
            await task
            elapsed_s = loop.time() - t0          # the feed's 1000 sleeps of 1 ms take longer on a loaded machine
            await ws.close()
            # at most one frame per display period of the time it took, never the 1 kHz stream
            assert 5 <= len(frames) <= 30.0 * elapsed_s + 2 and len(frames) < 1000 / 10, (len(frames), elapsed_s)
            ts = [f["t"] for f in frames]
            assert ts == sorted(ts)
            print(f"live channel: {backend.live.received} updates -> {len(frames)} frames")
    run(go())


def test_no_page_refers_outside_the_server(tmp_path, rules):
    async def go():
        async with served(tmp_path, rules) as (client, _b):
            await with_patient(client)
            for path in PAGES:
                _r, html = await page(client, path)
                assert "http://" not in html and "https://" not in html and "//cdn" not in html
            r = await client.get("/static/app.js")
            assert r.status == 200 and "http" not in (await r.text()).replace("location.protocol === \"https:\"", "")
    run(go())


def test_cookie_is_http_only_and_same_site(tmp_path, rules):
    async def go():
        async with served(tmp_path, rules) as (client, _b):
            r = await client.get("/patients")
            c = r.cookies[COOKIE]
            assert c["httponly"] and c["samesite"] == "Strict"
    run(go())
