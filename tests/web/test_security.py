"""rehab_hmi.web.security: hashed passwords, expiring sessions, CSRF and origin checks."""
from __future__ import annotations

import pytest

from rehab_hmi.web.security import (
    LOGIN_BUSY,
    LOGIN_OK,
    LOGIN_WRONG,
    HostCheck,
    LoginThrottle,
    SecurityError,
    Sessions,
    check_stored_hash,
    clean_user,
    csrf_ok,
    escaped,
    hash_password,
    host_name,
    is_loopback,
    require_password_for,
    safe_next,
    same_origin,
    verify_password,
)


def test_password_is_stored_hashed_salted_and_verified():
    h = hash_password("correct horse")
    assert "correct horse" not in h and h.startswith("scrypt$")
    assert verify_password("correct horse", h)
    assert not verify_password("correct hors", h)
    assert hash_password("correct horse") != h          # a new salt each time
    assert not verify_password("x", "not a hash")
    with pytest.raises(SecurityError):
        hash_password("")


def test_a_clear_text_password_file_is_refused():
    check_stored_hash(hash_password("pw"))
    with pytest.raises(SecurityError, match="hash"):
        check_stored_hash("hunter2")


def test_binding_beyond_loopback_needs_a_password():
    assert is_loopback("127.0.0.1") and is_loopback("::1") and is_loopback("localhost")
    assert not is_loopback("0.0.0.0") and not is_loopback("192.168.1.5") and not is_loopback("")
    require_password_for("127.0.0.1", None)
    require_password_for("0.0.0.0", hash_password("pw"))
    with pytest.raises(SecurityError, match="needs a password"):
        require_password_for("0.0.0.0", None)


def test_sessions_expire_when_idle_and_after_their_maximum_age():
    now = [0.0]
    s = Sessions(ttl_s=10.0, max_age_s=25.0, clock=lambda: now[0])
    a = s.open("therapist")
    now[0] = 9.0
    assert s.get(a.sid) is a                             # used: the idle timer restarts
    now[0] = 18.0
    assert s.get(a.sid) is a
    now[0] = 26.0
    assert s.get(a.sid) is None                          # too old, although used
    b = s.open("t2")
    now[0] = 36.5
    assert s.get(b.sid) is None                          # idle too long
    assert s.get("forged") is None and s.get(None) is None
    c = s.open("t3")
    s.close(c.sid)
    assert s.get(c.sid) is None


def test_csrf_token_and_origin_checks():
    s = Sessions().open("therapist")
    assert csrf_ok(s, s.csrf)
    assert not csrf_ok(s, "") and not csrf_ok(s, None) and not csrf_ok(s, s.csrf + "x") and not csrf_ok(None, s.csrf)
    assert same_origin("http://127.0.0.1:8080", None, "127.0.0.1:8080")
    assert same_origin(None, "http://127.0.0.1:8080/live", "127.0.0.1:8080")
    assert not same_origin("http://evil.example", None, "127.0.0.1:8080")
    assert not same_origin("null", None, "127.0.0.1:8080")
    assert not same_origin(None, None, "127.0.0.1:8080")
    assert not same_origin("https://127.0.0.1:8080", None, "127.0.0.1:8080")          # the scheme counts
    assert same_origin("https://127.0.0.1:8080", None, "127.0.0.1:8080", scheme="https")
    assert not same_origin("http://127.0.0.1:8080", None, "127.0.0.1:8080", scheme="https")


@pytest.mark.parametrize("raw", ["/\t/evil.example/phish", "//evil.example", "/\\evil.example", "https://evil.example",
                                 "javascript:alert(1)", "/\n/x", "", None, "/ok\u00a0", "patients", "/a\\b"])
def test_next_is_only_a_path_of_this_server(raw):
    assert safe_next(raw) == "/patients"


def test_a_same_origin_next_is_kept():
    assert safe_next("/results?patient=P1") == "/results?patient=P1" and safe_next("/live") == "/live"


def test_host_check_accepts_loopback_the_bound_address_and_the_configured_names():
    assert host_name("LocalHost:8080") == "localhost" and host_name("[::1]:80") == "::1"
    assert host_name("a:b:c") == "" and host_name("[::1]x") == "" and host_name("h:８０") == ""
    local = HostCheck("127.0.0.1")
    assert local("127.0.0.1:8080") and local("localhost:1") and local("[::1]:8080") and local("localhost")
    assert not local("attacker.example:8080") and not local("10.0.0.5:8080") and not local("") and not local(None)
    named = HostCheck("192.168.1.5", ["screen.clinic"])
    assert named("192.168.1.5:8443") and named("SCREEN.clinic:8443") and not named("other.clinic")
    anywhere = HostCheck("0.0.0.0")
    assert anywhere("10.1.2.3:8080") and anywhere("[fe80::1]:8080") and not anywhere("rebound.example:8080")


def test_a_login_name_is_cleaned_and_bounded():
    assert clean_user("t1\nWARNING forged") == "t1 WARNING forged"
    assert clean_user("\u202eevil\u2066") == "evil"
    assert clean_user("x" * 100) == "x" * 32
    assert clean_user("") == clean_user(None) == clean_user("\n\t") == "therapist"
    assert clean_user("Dr. Ümit-Öz@clinic_2") == "Dr. Ümit-Öz@clinic_2"
    assert escaped("a\nb\u202e") == "a\\nb\\u202e"


def test_a_live_page_keeps_its_session_until_its_maximum_age():
    now = [0.0]
    s = Sessions(ttl_s=10.0, max_age_s=100.0, clock=lambda: now[0], max_sessions=3)
    a = s.open("watcher")
    a.pages = 1
    now[0] = 50.0
    assert s.alive(a) and s.get(a.sid) is a
    now[0] = 101.0
    assert not s.alive(a) and s.get(a.sid) is None
    for k in range(5):                  # bounded: the least recently used without a page goes first
        now[0] = 102.0 + k
        s.open(f"u{k}")
    assert len(s) == 3


def test_login_throttle_checks_one_at_a_time_backs_off_and_refuses_a_flood():
    import asyncio

    async def go():
        th = LoginThrottle(base_s=0.01, max_s=0.04, max_pending=4)
        running, most = [0], [0]

        async def wrong():
            running[0] += 1
            most[0] = max(most[0], running[0])
            await asyncio.sleep(0.001)
            running[0] -= 1
            return False

        outcomes = await asyncio.gather(*(th.attempt("10.0.0.9", wrong) for _ in range(32)))
        assert outcomes.count(LOGIN_WRONG) == 4 and outcomes.count(LOGIN_BUSY) == 28
        assert most[0] == 1                          # one check at a time
        assert th.refused == 28
        c = th._clients["10.0.0.9"]
        assert c.failures == 4
        assert await th.attempt("10.0.0.8", wrong) == LOGIN_WRONG          # another client: its own count
        assert th._clients["10.0.0.8"].failures == 1

        async def right():
            return True

        assert await th.attempt("10.0.0.9", right) == LOGIN_OK
        assert c.failures == 0

    asyncio.run(go())


def test_login_throttle_delay_doubles_per_failure():
    import asyncio

    now, slept = [0.0], []

    async def sleep(dt):
        slept.append(dt)
        now[0] += dt

    async def wrong():
        return False

    async def go():
        th = LoginThrottle(base_s=1.0, max_s=30.0, clock=lambda: now[0], sleep=sleep)
        for _ in range(7):
            assert await th.attempt("c", wrong) == LOGIN_WRONG
            assert th.delay_s("c") == 0.0            # the answer waited the delay out
        assert slept == [1.0, 2.0, 4.0, 8.0, 16.0, 30.0, 30.0]

    asyncio.run(go())
