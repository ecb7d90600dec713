"""The emergency stop against a real plant (rehab_hw_sim's plant node, in this process) through the web
executable as a real process with a password: from a live page whose session has ended (headless Chromium),
and during a flood of wrong logins. Both tests change the plant's own state; the first saves the page's
screenshot (docs/screenshots/estop_session_ended.png with REHAB_SCREENSHOTS=docs/screenshots)."""
from __future__ import annotations

import asyncio
import re
import threading
import time

import pytest
from browser import chromium, screenshot
from ros_harness import Harness, params, ros_context  # noqa: F401 - the rclpy context fixture
from web_helpers import web_node

from rehab_hmi.web.security import hash_password

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")
PASSWORD = "s3cret-screen"
FLOOD = 32
#: a wrong password's first answer waits this long (the node's login_backoff_s), doubled per failure
BACKOFF_S = 5.0
ESTOP = 2           # rehab_contracts.codes.SafetyState.ESTOP (the plant's simulation state)


@pytest.fixture(scope="module")
def plant_and_screen(tmp_path_factory):
    from rehab_hw_sim.plant_node import PlantNode

    tmp = tmp_path_factory.mktemp("estop")
    h = Harness()
    plant = h.add(PlantNode(parameter_overrides=params(patient_share=0.0, pedal_noise_std_n=0.0)))
    spin = threading.Thread(target=h.executor.spin, name="plant", daemon=True)
    spin.start()
    (tmp / "pw").write_text(hash_password(PASSWORD))
    log = None
    try:
        with web_node(tmp, "port:=0", f"db:={tmp / 'db.sqlite'}", f"password_file:={tmp / 'pw'}",
                      f"login_backoff_s:={BACKOFF_S}") as (url, log):
            yield {"plant": plant, "url": url.rstrip("/"), "tmp": tmp, "harness": h}
    finally:
        h.executor.shutdown()
        spin.join(10)
        h.close()
        if log is not None:
            print(log.read_text()[-3000:])


def reset_plant(plant, harness) -> None:
    from rehab_contracts.topics import RESET_SERVICE
    from rehab_msgs.srv import StopReset

    node = harness.helper(f"resetter_{time.monotonic_ns()}")
    client = node.create_client(StopReset, RESET_SERVICE)
    assert client.wait_for_service(timeout_sec=30.0)
    fut = client.call_async(StopReset.Request(requester="test", reason="between tests"))
    t_end = time.monotonic() + 30
    while not fut.done() and time.monotonic() < t_end:
        time.sleep(0.02)
    assert fut.done() and plant.sim.safety.state == 0


async def logged_in(session, url) -> str:
    """Log `session` in; the live page's CSRF token, once the screen reaches the plant (a reset answered)."""
    r = await session.post(url + "/login", data={"password": PASSWORD}, headers={"Origin": url})
    assert r.status == 200 and r.url.path == "/patients", await r.text()
    html = await (await session.get(url + "/live")).text()
    csrf = re.search(r'name="csrf" value="([^"]+)"', html).group(1)
    t_end = time.monotonic() + 60
    while time.monotonic() < t_end:          # the web node discovers the plant's services
        r = await session.post(url + "/api/reset", headers={"Origin": url, "X-CSRF-Token": csrf})
        if r.status == 200:
            return csrf
        await asyncio.sleep(0.2)
    raise AssertionError("the screen never reached the plant's /rehab/reset")


def test_the_stop_from_a_live_page_whose_session_ended(plant_and_screen):
    """The page stays open after its session is logged out elsewhere: its WebSocket closes, and the button
    still stops the plant and says that the plant confirmed."""
    import urllib.request

    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    env = plant_and_screen
    url, plant = env["url"], env["plant"]
    reset_plant(plant, env["harness"])
    d = chromium(env["tmp"] / "profile")
    try:
        d.get(url + "/live")
        d.find_element(By.ID, "f-password").send_keys(PASSWORD)
        d.find_element(By.ID, "login").click()
        # the login form is served at /live itself: the URL says nothing; the session's cookie does
        WebDriverWait(d, 30).until(lambda d: any(c["name"] == "rehab_session" for c in d.get_cookies()))
        WebDriverWait(d, 30).until(lambda d: d.current_url.endswith("/live") and d.find_elements(By.ID, "estop-form"))
        cookie = {c["name"]: c["value"] for c in d.get_cookies()}["rehab_session"]
        csrf = d.find_element(By.ID, "estop-form").find_element(By.NAME, "csrf").get_attribute("value")
        req = urllib.request.Request(url + "/logout", data=f"csrf={csrf}".encode(), method="POST",
                                     headers={"Origin": url, "Cookie": f"rehab_session={cookie}"})
        urllib.request.urlopen(req).close()                  # the session ends outside the page
        WebDriverWait(d, 30).until(lambda d: "log in again" in d.find_element(By.ID, "safety-reason").text)
        assert plant.sim.safety.state == 0
        d.find_element(By.ID, "estop").click()
        WebDriverWait(d, 30).until(lambda d: d.find_element(By.ID, "estop").get_attribute("data-confirmed"))
        text = d.find_element(By.ID, "command-result").text
        assert d.find_element(By.ID, "estop").get_attribute("data-confirmed") == "yes", text
        assert "EMERGENCY STOP CONFIRMED by the plant" in text and "not identified" in text
        assert plant.sim.safety.state == ESTOP
        assert "unidentified" in plant.sim.safety.reason and "logged out or expired" in plant.sim.safety.reason
        screenshot(d, "estop_session_ended")
    finally:
        d.quit()


def test_the_stop_does_not_wait_behind_a_flood_of_wrong_logins(plant_and_screen):
    """32 concurrent wrong logins, then the stop: the plant stops, and the stop is answered before any wrong
    password is (a wrong password is answered only after the client's back-off; the hashes run off the
    event loop, one at a time)."""
    import aiohttp

    env = plant_and_screen
    url, plant = env["url"], env["plant"]
    reset_plant(plant, env["harness"])
    done: list[tuple[str, int, float]] = []

    async def wrong_login() -> None:
        async with aiohttp.ClientSession() as s:
            r = await s.post(url + "/login", data={"password": "wrong"}, headers={"Origin": url})
            done.append(("login", r.status, time.monotonic()))

    async def go():
        async with aiohttp.ClientSession(cookie_jar=aiohttp.CookieJar(unsafe=True)) as me:   # an IP address
            csrf = await logged_in(me, url)
            flood = [asyncio.create_task(wrong_login()) for _ in range(FLOOD)]
            await asyncio.sleep(0)
            t0 = time.monotonic()
            r = await me.post(url + "/api/estop", headers={"Origin": url, "X-CSRF-Token": csrf})
            j = await r.json()
            done.append(("estop", r.status, time.monotonic()))
            status = await me.get(url + "/api/status")
            done.append(("status", status.status, time.monotonic()))
            t_end = time.monotonic() + 120       # the first wrong password's answer (the rest wait longer)
            while not any(w == "login" and st == 401 for w, st, _t in done) and time.monotonic() < t_end:
                await asyncio.sleep(0.05)
            for task in flood:
                task.cancel()
            await asyncio.gather(*flood, return_exceptions=True)
            return j, t0

    j, t0 = asyncio.run(go())
    assert j["confirmed"] and j["identified"], j
    assert plant.sim.safety.state == ESTOP and "therapist:therapist" in plant.sim.safety.reason
    logins = [s for what, s, _t in done if what == "login"]
    first_401 = next(t for what, s, t in done if what == "login" and s == 401)
    estop_t = next(t for what, _s, t in done if what == "estop")
    print(f"e-stop during {FLOOD} wrong logins: answered in {1000 * (estop_t - t0):.0f} ms; first wrong password "
          f"answered after {1000 * (first_401 - t0):.0f} ms; {logins.count(429)} refused at once (429), "
          f"{logins.count(401)} checked (401)")
    assert estop_t < first_401 and next(t for w, _s, t in done if w == "status") < first_401
    assert set(logins) == {401, 429}                                    # none got in
    assert logins.count(429) >= FLOOD - 4                              # refused at once, never hashed
