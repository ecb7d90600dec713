"""The screen's 3D view (three.js + urdf-loader from npm) in headless Chromium, on the app served from this
process with a fake backend: the live page poses the robot by the live channel's joint angles, a finished
session's results page replays its bag's angles, and a URDF whose meshes cannot be fetched is drawn with
simple link geometry. Link positions are checked against Pinocchio's forward kinematics of the same URDF.
Screenshots: robot3d_live, robot3d_replay, robot3d_meshes (docs/screenshots with REHAB_SCREENSHOTS)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from browser import ROOT, chromium, screenshot
from web_helpers import FakeBackend, ThreadedServer

from rehab_hmi.core.database import Database
from rehab_hmi.core.profile import make_profile
from rehab_hmi.web.app import Config, make_app
from rehab_hmi.web_node import find_node_modules, find_vendor_dir

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")
LEG = (ROOT / "ros_ws" / "src" / "rehab_hw_sim" / "urdf" / "zhang2011_leg.urdf").read_text()
#: a public-robot style description: links drawn by meshes in a ROS package the page cannot reach
MESHES = """<?xml version="1.0"?>
<robot name="two_meshes">
  <link name="base"/>
  <link name="upper"><visual><geometry><mesh filename="package://nowhere/meshes/upper.stl"/></geometry></visual>
    <inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="lower"><visual><geometry><mesh filename="package://nowhere/meshes/lower.dae"/></geometry></visual>
    <inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="tip"/>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/><origin xyz="0 0 0.3"/>
    <axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="10" velocity="2"/></joint>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="lower"/><origin xyz="0 0 0.4"/>
    <axis xyz="1 0 0"/><limit lower="-2" upper="2" effort="10" velocity="2"/></joint>
  <joint name="tip_fixed" type="fixed"><parent link="lower"/><child link="tip"/><origin xyz="0 0.1 0.3"/></joint>
</robot>"""


def fk(urdf: str, names: list[str], q_rad: list[float], link: str) -> np.ndarray:
    import pinocchio as pin

    model = pin.buildModelFromXML(urdf)
    data = model.createData()
    q = pin.neutral(model)
    for n, v in zip(names, q_rad, strict=True):
        q[model.joints[model.getJointId(n)].idx_q] = v
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    return np.array(data.oMf[model.getFrameId(link)].translation)


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    d = chromium(tmp_path_factory.mktemp("robot3d") / "profile")
    d.set_page_load_timeout(30)
    yield d
    d.quit()


@pytest.fixture
def served(tmp_path, rules):
    backend = FakeBackend()
    modules = find_node_modules()
    assert modules is not None, "three.js and urdf-loader are not installed (scripts/bootstrap runs npm ci)"
    cfg = Config(db_path=str(tmp_path / "rehab.db"), rules=rules, vendor_dir=find_vendor_dir(), modules_dir=modules)
    server = ThreadedServer(make_app(backend, cfg))
    yield server, backend, cfg
    server.close()


def wait(driver, cond, timeout=30.0):
    from selenium.webdriver.support.ui import WebDriverWait

    return WebDriverWait(driver, timeout, poll_frequency=0.05).until(lambda d: cond(d))


def ready(d) -> bool:
    return d.execute_script("return document.getElementById('robot3d').dataset.ready === '1'") or \
        bool(d.execute_script("return document.getElementById('robot3d-note').textContent.includes('failed')"))


def live_view_of(urdf: str, served, browser):
    """The live page of a plant whose description is `urdf`, once its 3-D view is drawn (or failed): the
    driver and the fake backend."""
    server, backend, _cfg = served
    backend.urdf = urdf
    browser.get(server.url + "/live")
    wait(browser, ready)
    return browser, backend


def test_the_live_page_poses_the_robot_by_the_live_angles(served, browser):
    d, backend = live_view_of(LEG, served, browser)
    assert "failed" not in d.execute_script("return document.getElementById('robot3d-note').textContent")
    names = ["hip_flexion", "knee_flexion"]
    for k, (hip, knee) in enumerate(((20.0, -30.0), (45.0, -80.0), (-10.0, -5.0))):
        backend.live.update(t=float(k), joints=names, q_deg=[hip, knee], plant_state="OK")
        want = [math.radians(hip), math.radians(knee)]
        wait(d, lambda d, want=want: abs(d.execute_script("return rehab.robot3d.angle('knee_flexion')") - want[1])
             < 1e-9)
        assert d.execute_script("return rehab.robot3d.angle('hip_flexion')") == pytest.approx(want[0], abs=1e-9)
        for link in ("crus", "foot"):
            got = np.array(d.execute_script(f"return rehab.robot3d.linkPosition('{link}')"))
            assert np.allclose(got, fk(LEG, names, want, link), atol=1e-6), (link, got)
    assert d.execute_script("return rehab.robot3d.drawnPixels()") > 2000       # the leg is on the canvas
    assert not d.execute_script("return rehab.robot3d.simple")                  # the URDF's own cylinders
    screenshot(d, "robot3d_live")


def test_a_finished_session_is_replayed_in_3d(served, browser):
    server, backend, cfg = served
    with Database(cfg.db_path) as db:
        db.add_patient(make_profile(mass_kg=70, height_m=1.75, age_years=40, muscle_tone=0, patient_id="R3"))
        sid = db.start_session("R3", "passive", "knee_flexion", {}, "")
        db.finish_session(sid, "completed", "", results={}, stops=[])
    t = np.linspace(0.0, 2.0, 201)
    knee = -20.0 - 40.0 * np.sin(np.pi * t)
    backend.series_data = {"joint": "knee_flexion", "t": t.tolist(), "q_deg": knee.tolist(), "qd_deg": knee.tolist(),
                           "tf": t.tolist(), "force_n": (0 * t).tolist(), "sensor": "torque [N m]", "note": "",
                           "joints": ["hip_flexion", "knee_flexion"], "q_all_deg": [[30.0] * t.size, knee.tolist()],
                           "urdf": LEG}
    d = browser
    d.get(server.url + f"/results/{sid}")
    wait(d, ready)
    assert d.execute_script("return rehab.robot3d.angle('knee_flexion')") == pytest.approx(math.radians(knee[0]))
    d.execute_script("const s = document.getElementById('robot3d-time'); s.value = 100;"
                     "s.dispatchEvent(new Event('input'))")
    assert d.execute_script("return rehab.robot3d.angle('knee_flexion')") == pytest.approx(math.radians(knee[100]))
    got = np.array(d.execute_script("return rehab.robot3d.linkPosition('foot')"))
    assert np.allclose(got, fk(LEG, ["hip_flexion", "knee_flexion"], [math.radians(30.0), math.radians(knee[100])],
                                "foot"), atol=1e-6)
    d.execute_script("document.getElementById('robot3d-time').value = 0;"
                     "document.getElementById('robot3d-time').dispatchEvent(new Event('input'))")
    d.find_element("id", "robot3d-play").click()          # plays at the bag's pace to its end
    wait(d, lambda d: d.find_element("id", "robot3d-t").text == "2.00 s", 60)
    assert d.execute_script("return rehab.robot3d.angle('knee_flexion')") == pytest.approx(math.radians(knee[-1]))
    d.execute_script("const s = document.getElementById('robot3d-time'); s.value = 50;"
                     "s.dispatchEvent(new Event('input'))")
    screenshot(d, "robot3d_replay")


def test_meshes_the_page_cannot_fetch_become_simple_link_geometry(served, browser):
    d, backend = live_view_of(MESHES, served, browser)
    note = d.execute_script("return document.getElementById('robot3d-note').textContent")
    assert "2 mesh(es) not resolved: simple link geometry shown" in note
    assert d.execute_script("return rehab.robot3d.simple")
    names, q = ["shoulder", "elbow"], [math.radians(40.0), math.radians(-60.0)]
    backend.live.update(t=1.0, joints=names, q_deg=[40.0, -60.0])
    wait(d, lambda d: abs(d.execute_script("return rehab.robot3d.angle('elbow')") - q[1]) < 1e-9)
    got = np.array(d.execute_script("return rehab.robot3d.linkPosition('tip')"))
    assert np.allclose(got, fk(MESHES, names, q, "tip"), atol=1e-6), got
    assert d.execute_script("return rehab.robot3d.drawnPixels()") > 1000       # the rods and balls are drawn
    screenshot(d, "robot3d_meshes")


def test_the_live_view_waits_for_the_plants_description(served, browser):
    server, backend, _cfg = served
    backend.urdf = None                                    # no plant yet
    d = browser
    d.get(server.url + "/live")
    wait(d, lambda d: "waiting" in d.execute_script("return document.getElementById('robot3d-note').textContent"))
    backend.urdf = LEG                                     # the plant comes up
    wait(d, ready)
    assert d.execute_script("return rehab.robot3d.angle('knee_flexion')") == 0.0
