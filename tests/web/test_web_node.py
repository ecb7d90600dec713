"""The web executable's start-up checks (a real process): beyond loopback it refuses to start without a
hashed password, and it refuses a clear-text password file."""
from __future__ import annotations

import subprocess
from urllib.parse import urlsplit

import pytest
from web_helpers import web_node

from rehab_hmi.web.security import hash_password
from rehab_tools.web_process import web_node_command


def run_web(*params: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run(web_node_command(*params), capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("password", [None, "hunter2"])
def test_beyond_loopback_needs_a_hashed_password(tmp_path, password):
    params = ["host:=0.0.0.0", "port:=0", f"db:={tmp_path / 'db.sqlite'}"]
    if password is not None:
        (tmp_path / "pw").write_text(password)          # clear text: not accepted
        params.append(f"password_file:={tmp_path / 'pw'}")
    r = run_web(*params)
    assert r.returncode == 2
    assert "refused to start" in r.stderr and ("needs a password" in r.stderr or "hash" in r.stderr)


def test_with_a_hashed_password_it_serves_and_asks_for_a_login(tmp_path):
    import urllib.error
    import urllib.request

    (tmp_path / "pw").write_text(hash_password("s3cret") + "\n")
    with web_node(tmp_path, "host:=0.0.0.0", "port:=0", f"db:={tmp_path / 'db.sqlite'}",
                  f"password_file:={tmp_path / 'pw'}") as (served, _):
        assert served.startswith("http://0.0.0.0:"), served
        url = f"http://127.0.0.1:{urlsplit(served).port}"
        with urllib.request.urlopen(url + "/patients") as r:      # redirected to the login page
            assert r.url.endswith("/login?next=/patients") and 'type="password"' in r.read().decode()
        with pytest.raises(urllib.error.HTTPError) as err:
            urllib.request.urlopen(urllib.request.Request(url + "/api/reset", b"", method="POST"))
        assert err.value.code == 401
        with pytest.raises(urllib.error.HTTPError) as err:      # the stop is sent all the same: no plant here
            urllib.request.urlopen(urllib.request.Request(url + "/api/estop", b"", method="POST"))
        text = err.value.read().decode()
        assert err.value.code == 503 and "did not confirm" in text and "not identified" in text


def test_tls_serves_https_with_a_secure_cookie(tmp_path):
    import ssl
    import urllib.request

    cert, key = tmp_path / "cert.pem", tmp_path / "key.pem"
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "1", "-subj", "/CN=localhost",
                    "-keyout", str(key), "-out", str(cert)], check=True, capture_output=True)
    with web_node(tmp_path, "port:=0", f"db:={tmp_path / 'db.sqlite'}", f"tls_cert:={cert}",
                  f"tls_key:={key}") as (url, _):
        assert url.startswith("https://"), url
        ctx = ssl.create_default_context(cafile=str(cert))
        ctx.check_hostname = False
        with urllib.request.urlopen(url + "patients", context=ctx) as r:
            cookie = r.headers["Set-Cookie"]
            assert r.status == 200 and "Secure" in cookie and "HttpOnly" in cookie
    assert run_web("port:=0", f"db:={tmp_path / 'db2.sqlite'}", f"tls_cert:={cert}").returncode == 2   # no key


def test_an_ipv6_host_is_read_as_an_address_not_a_traceback(tmp_path):
    r = run_web("host:=::", "port:=0", f"db:={tmp_path / 'db.sqlite'}")       # every interface, no password
    assert r.returncode == 2 and "needs a password" in r.stderr and "Traceback" not in r.stderr, r.stderr
    r = run_web("port:=[", f"db:={tmp_path / 'db.sqlite'}")                 # a value rcl cannot read: one line
    assert r.returncode == 2 and "refused to start" in r.stderr and "Traceback" not in r.stderr, r.stderr


def test_hsts_and_nosniff_under_tls(tmp_path):
    import ssl
    import urllib.request

    cert, key = tmp_path / "cert.pem", tmp_path / "key.pem"
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "1", "-subj", "/CN=localhost",
                    "-keyout", str(key), "-out", str(cert)], check=True, capture_output=True)
    with web_node(tmp_path, "host:=::1", "port:=0", f"db:={tmp_path / 'db.sqlite'}", f"tls_cert:={cert}",
                  f"tls_key:={key}") as (url, log):
        assert url.startswith("https://[::1]:"), log.read_text()
        ctx = ssl.create_default_context(cafile=str(cert))
        ctx.check_hostname = False
        for path in ("patients", "api/status"):
            with urllib.request.urlopen(url + path, context=ctx) as r:
                assert r.headers["Strict-Transport-Security"].startswith("max-age=")
                assert r.headers["X-Content-Type-Options"] == "nosniff"
