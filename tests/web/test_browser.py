"""End to end in headless Chromium: add a patient, start a passive knee session, see the live plot update,
press the emergency stop and see the plant's state on the page within a second, reset, a second exercise in
the same graph, open the results (with the bag's plots once the graph has stopped). Each step saves a
screenshot of its page to docs/screenshots/. The tests run in order on one screen and one browser."""
from __future__ import annotations

import time

import pytest
from browser import Screen, chromium, screenshot

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


@pytest.fixture(scope="module")
def env(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("screen")
    state = {"tmp": tmp, "db": tmp / "rehab.db"}
    state["screen"] = Screen(tmp, state["db"])
    driver = chromium(tmp / "chromium-profile")
    driver.set_page_load_timeout(30)
    state["driver"] = driver
    yield state
    driver.quit()
    print(state["screen"].stop()[-2000:])


def by_id(driver, i):
    from selenium.webdriver.common.by import By

    return driver.find_element(By.ID, i)


def wait(driver, cond, timeout=30.0, poll=0.05):
    from selenium.webdriver.support.ui import WebDriverWait

    return WebDriverWait(driver, timeout, poll_frequency=poll).until(lambda d: cond(d))


def fill(driver, values: dict[str, str]):
    from selenium.webdriver.support.ui import Select

    for k, v in values.items():
        el = by_id(driver, f"f-{k}")
        if el.tag_name == "select":
            Select(el).select_by_value(v)
        else:
            el.clear()
            el.send_keys(v)


def test_add_a_patient(env):
    d, url = env["driver"], env["screen"].url
    d.get(url + "/patients")
    assert by_id(d, "no-patients")
    fill(d, {"patient_id": "B1", "name": "Browser", "age_years": "35", "height_m": "1.75", "mass_kg": "140",
             "muscle_tone": "0"})
    by_id(d, "add").click()
    err = wait(d, lambda d: by_id(d, "err-mass_kg"))
    assert "out of range" in err.text                   # next to the field, the form kept
    screenshot(d, "patients_validation")
    fill(d, {"mass_kg": "70"})
    by_id(d, "add").click()
    row = wait(d, lambda d: d.find_element("css selector", 'tr[data-patient="B1"]'))
    assert "passive" in row.text and "added patient B1" in by_id(d, "notice").text
    screenshot(d, "patients")
    d.get(url + "/patients/B1/edit")
    fill(d, {"calf_length_m": "0.9"})
    by_id(d, "save").click()
    assert "out of range" in wait(d, lambda d: by_id(d, "err-calf_length_m")).text
    fill(d, {"calf_length_m": "0.45"})
    screenshot(d, "patient_edit")
    by_id(d, "save").click()
    wait(d, lambda d: "saved patient B1" in by_id(d, "notice").text)


def test_new_session_offers_only_what_the_rules_allow_and_shows_refusals(env, rules):
    from selenium.webdriver.common.by import By

    from rehab_hmi.web.app import WEB_EXERCISES

    d, url = env["driver"], env["screen"].url
    d.get(url + "/session/new?patient=B1")
    options = [o.get_attribute("value") for o in by_id(d, "f-exercise").find_elements(By.TAG_NAME, "option")]
    assert options == [x for x in rules.exercises_for_tone(0) if x in WEB_EXERCISES]   # Table 1
    assert "isotonic" not in options
    assert "Table 1" in by_id(d, "refused-list").text
    fill(d, {"rom_start_deg": "10", "rom_end_deg": "170"})
    by_id(d, "start").click()
    ref = wait(d, lambda d: by_id(d, "refusal"))
    assert "Table 2" in ref.text
    screenshot(d, "new_session_refused")
    fill(d, {"rom_start_deg": "10", "rom_end_deg": "60", "speed_deg_s": "20", "repetitions": "3"})
    screenshot(d, "new_session")
    by_id(d, "start").click()
    wait(d, lambda d: d.current_url.endswith("/live"), 120)


def test_the_live_plot_updates(env):
    d = env["driver"]
    wait(d, lambda d: by_id(d, "st-exercise").text == "passive", 120)
    t1 = float(by_id(d, "st-t").text)
    f1 = int(by_id(d, "st-frames").text)
    wait(d, lambda d: float(by_id(d, "st-t").text) > t1 + 0.5 and int(by_id(d, "st-frames").text) > f1 + 10, 60)
    assert len(d.find_elements("css selector", ".plot canvas")) == 3
    assert by_id(d, "safety-state").text == "OK"
    # the robot in 3D: the plant's own URDF, posed by the same frames as the plots
    wait(d, lambda d: by_id(d, "robot3d").get_attribute("data-ready") == "1", 60)
    assert d.execute_script("return rehab.robot3d.drawnPixels()") > 2000
    t3 = float(by_id(d, "st-t").text)
    wait(d, lambda d: float(by_id(d, "st-t").text) > t3 + 0.3, 60)      # it moves with the session
    err = d.execute_script("const f = rehab.last, v = rehab.robot3d; return Math.max(...f.joints.map("
                           "(j, i) => Math.abs(v.angle(j) - f.q_deg[i] * Math.PI / 180)))")
    assert err < 1e-9
    screenshot(d, "live")


def test_the_emergency_stop_reaches_the_plant_and_shows_within_a_second(env):
    d = env["driver"]
    t0 = time.monotonic()
    by_id(d, "estop").click()
    wait(d, lambda d: by_id(d, "safety-state").text == "ESTOP", timeout=10.0, poll=0.01)
    # the page's own clock: from the e-stop's request to the plant's ESTOP shown (the browser's CPU,
    # shared with the graph here, is in it; the WebDriver's round trips are not)
    page_ms = d.execute_script("return rehab.marks.state_ESTOP - rehab.marks.estop")
    print(f"e-stop: plant ESTOP on the page {page_ms:.0f} ms after the request "
          f"({1000 * (time.monotonic() - t0):.0f} ms through WebDriver)")
    assert page_ms < 1000.0
    assert "therapist" in by_id(d, "safety-reason").text        # the plant's own reason
    screenshot(d, "live_estop")
    by_id(d, "reset").click()
    wait(d, lambda d: by_id(d, "safety-state").text == "OK", timeout=5.0)


def session_rows(d, url):
    d.get(url + "/results?patient=B1")
    return d.find_elements("css selector", "tr[data-session]")


def test_a_second_exercise_in_the_same_graph(env):
    d, url = env["driver"], env["screen"].url
    rows = wait(d, lambda d: [r for r in session_rows(d, url) if "stopped" in r.text], 60)
    assert "emergency" in rows[0].text or "category 0" in rows[0].text
    # the limb stands where the e-stop left it, anywhere in the first ROM (10..60 deg): an exercise that
    # starts outside its own ROM (20..50 deg) brings the limb in first, without an angle-limit stop
    d.get(url + "/session/new?patient=B1")
    fill(d, {"rom_start_deg": "20", "rom_end_deg": "50", "speed_deg_s": "30", "repetitions": "1"})
    by_id(d, "start").click()
    wait(d, lambda d: d.current_url.endswith("/live"), 60)
    rows = wait(d, lambda d: [r for r in session_rows(d, url) if "completed" in r.text], 180)
    assert len(session_rows(d, url)) == 2 and rows
    screenshot(d, "results")


def test_results_from_the_bag_and_the_database(env):
    d = env["driver"]
    print(env["screen"].stop()[-1500:])                 # the graph stops, its bag closes
    env["screen"] = Screen(env["tmp"], env["db"])
    url = env["screen"].url
    d.get(url + "/results?patient=B1")
    assert len(d.find_elements("css selector", "#plot-history canvas")) == 1
    sid = d.find_elements("css selector", "tr[data-session]")[-1].get_attribute("data-session")
    d.get(url + f"/results/{sid}")
    assert "completed" in by_id(d, "outcome").text
    wait(d, lambda d: len(d.find_elements("css selector", ".plot canvas")) == 2, 30)
    assert "still being recorded" not in by_id(d, "series-note").text
    # the 3D replay: the URDF the bag recorded, every joint's angle over the exercise
    wait(d, lambda d: by_id(d, "robot3d").get_attribute("data-ready") == "1", 30)
    assert int(by_id(d, "robot3d-time").get_attribute("max")) > 100
    d.execute_script("const s = document.getElementById('robot3d-time'); s.value = Math.floor(s.max / 2);"
                     "s.dispatchEvent(new Event('input'))")
    assert d.execute_script("return rehab.robot3d.drawnPixels()") > 2000
    screenshot(d, "session_result")


def test_login_with_a_password(tmp_path):
    """The web executable alone (no graph), bound beyond loopback with a hashed password: the login page."""
    from urllib.parse import urlsplit

    from web_helpers import web_node

    from rehab_hmi.web.security import hash_password

    (tmp_path / "pw").write_text(hash_password("s3cret"))
    with web_node(tmp_path, "host:=0.0.0.0", "port:=0", f"db:={tmp_path / 'db.sqlite'}",
                  f"password_file:={tmp_path / 'pw'}") as (url, _):
        d = chromium(tmp_path / "profile")
        try:
            d.get(f"http://127.0.0.1:{urlsplit(url).port}/live")
            assert "/login" in d.current_url
            fill(d, {"password": "wrong"})
            by_id(d, "login").click()
            assert "wrong password" in wait(d, lambda d: by_id(d, "login-error")).text
            screenshot(d, "login")
            fill(d, {"password": "s3cret"})
            by_id(d, "login").click()
            wait(d, lambda d: d.current_url.endswith("/live"))
            assert by_id(d, "estop").is_displayed()
        finally:
            d.quit()
