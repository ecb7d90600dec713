"""The safety supervisor: limits -> stop categories, only the therapist resets,
no session before the tare (akdogan2011 section 3.1.2.4)."""
from __future__ import annotations

import math

from rehab_hmi.core.supervisor import Limits, Supervisor, controlled_stop_reference

CATS = {"emergency_button": 0, "plant_fault": 0, "angle_limit": 1, "speed_limit": 1, "force_limit": 2,
        "taught_force_limit": 2, "sensor_fault": 1}
D = math.pi / 180


def sup(**kw) -> Supervisor:
    return Supervisor(Limits(150.0, 120 * D, (20 * D, 80 * D), 5 * D), CATS, **kw)


def test_no_session_before_the_tare():
    s = sup()
    assert "tare" in s.may_start()
    s.tared = True
    assert s.may_start() is None


def test_each_event_triggers_its_category():
    cases = [((50 * D, 0.0, 151.0), "force_limit", 2), ((86 * D, 0.0, 0.0), "angle_limit", 1),
             ((14 * D, 0.0, 0.0), "angle_limit", 1), ((50 * D, 130 * D, 0.0), "speed_limit", 1),
             ((float("nan"), 0.0, 0.0), "sensor_fault", 1)]
    for args, event, cat in cases:
        s = sup(tared=True)
        st = s.check(1.0, *args)
        assert st is not None and st.event == event and st.category == cat, (args, st)
    s = sup(tared=True)
    assert s.check(1.0, 84 * D, 100 * D, 149.0) is None       # inside every limit (the margin is 5 deg)
    assert s.check(1.0, 50 * D, 0, 0, plant_fault="plant ESTOP: limit switch").category == 0
    s = sup(tared=True)
    assert s.check(1.0, 50 * D, 0.0, 60.0, taught_force_limit_n=58.0).event == "taught_force_limit"


def test_a_stop_is_latched_and_only_the_therapist_resets_it():
    s = sup(tared=True)
    s.check(1.0, 50 * D, 0.0, 200.0)
    assert s.stopped and s.check(2.0, 50 * D, 0.0, 0.0) is None   # latched: no new stop, still stopped
    for who in ("", "patient", "plant", "controller", "therapistX"):
        ok, msg = s.reset(who)
        assert not ok and "therapist" in msg and s.stopped
    ok, msg = s.reset("therapist:anna")
    assert ok and "category 2" in msg and not s.stopped
    s.check(3.0, 50 * D, 0.0, 200.0)
    assert s.reset("cli")[0] and s.may_start() is None


def test_an_emergency_button_overrides_a_controlled_stop():
    s = sup(tared=True)
    s.check(1.0, 86 * D, 0.0, 0.0)
    assert s.stop.category == 1
    st = s.emergency_button(1.1, "therapist", "patient in pain")
    assert st.category == 0 and s.stop.category == 0 and "patient in pain" in st.reason


def test_controlled_stop_reference_decelerates_to_rest():
    q0, v0, ramp = 0.5, 0.4, 0.3
    q, v, a = controlled_stop_reference(q0, v0, ramp, 0.0)
    assert (q, v) == (q0, v0) and a < 0
    q, v, _ = controlled_stop_reference(q0, v0, ramp, 1.0)
    assert v == 0.0 and math.isclose(q, q0 + v0 * ramp / 2)


def test_an_approach_from_outside_the_rom_is_allowed_and_then_the_band_narrows():
    s = sup(tared=True)
    s.start_from(95 * D)                            # left there by an earlier stop: 15 deg beyond the ROM
    assert s.check(1.0, 95 * D, 0.0, 0.0) is None    # where it stands is not a limit event
    assert s.check(1.1, 99 * D, 0.0, 0.0) is None    # within the margin of the approach's start
    st = s.check(1.2, 101 * D, 0.0, 0.0)             # further out than it started: the angle limit
    assert st.event == "angle_limit" and "approach from 95.0 deg" in st.reason
    s = sup(tared=True)
    s.start_from(95 * D)
    assert s.check(1.0, 70 * D, 0.0, 0.0) is None    # in the ROM: the approach is over
    st = s.check(1.1, 90 * D, 0.0, 0.0)              # the ROM's own band again (80 + 5)
    assert st.event == "angle_limit" and "approach" not in st.reason
    s = sup(tared=True)
    s.start_from(50 * D)                             # inside the ROM: nothing widens
    assert s.limits.approach_from is None and s.check(1.0, 86 * D, 0.0, 0.0).event == "angle_limit"
