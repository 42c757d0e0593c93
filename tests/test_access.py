"""The access token beyond loopback: every route but the static files needs it; the page takes it
from its URL once (an HttpOnly, SameSite=Strict cookie); wrong, missing or misplaced tokens are a
401 that names no recording."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
from synthetic_data import SYN_SEQ

from app import create_app
from app.access import is_loopback

TOKEN = "s3cret-token-of-the-lab-0123"
BASE = f"/api/frames/{SYN_SEQ}/0000000000"


@pytest.fixture()
def guarded(synthetic_root, tmp_path):
    app = create_app({"DATA_DIR": str(synthetic_root), "ANNOTATIONS_DIR": str(tmp_path / "ann"),
                      "ACCESS_TOKEN": TOKEN, "TESTING": True})
    return app.test_client()


@pytest.mark.parametrize("headers, query", [
    ({}, ""),                                               # no token
    ({"Authorization": "Bearer wrong-token-wrong-token"}, ""),  # a wrong one
    ({"Authorization": TOKEN}, ""),                         # not a bearer token
    ({"X-Latte-Token": TOKEN}, ""),                         # a header nobody reads
    ({}, f"?token={TOKEN}"),                                # in the query of an API route
])
def test_requests_without_the_token_get_401_and_learn_nothing(guarded, headers, query):
    for method, path in (("GET", "/api/sequences"), ("GET", f"{BASE}/points"), ("PUT", f"{BASE}/annotation"),
                         ("GET", f"/api/sequences/{SYN_SEQ}/export?format=json")):
        r = guarded.open(path + (query if "?" not in path else ""), method=method, headers=headers,
                         json={"revision": 0, "boxes": []} if method == "PUT" else None)
        assert r.status_code == 401 and r.get_json()["error"] == "unauthorized", path
        assert SYN_SEQ.encode() not in r.data and b"drive" not in r.data
    assert guarded.get("/", headers=headers).status_code == 401 or query


def test_the_page_takes_the_token_once_and_keeps_it_in_a_cookie(guarded):
    r = guarded.get(f"/?token={TOKEN}")
    assert r.status_code == 303 and r.headers["Location"] == "/"
    cookie = r.headers["Set-Cookie"]
    assert "latte_token=" in cookie and "HttpOnly" in cookie and "SameSite=Strict" in cookie
    assert guarded.get("/").status_code == 200  # the cookie now
    assert guarded.get("/api/sequences").get_json()["sequences"][0]["id"] == SYN_SEQ
    assert guarded.get("/?token=wrong").status_code == 200  # the cookie still; a wrong query changes nothing


def test_api_clients_use_a_bearer_token_and_static_files_are_open(guarded):
    r = guarded.get("/api/sequences", headers={"Authorization": f"Bearer {TOKEN}"})
    assert r.status_code == 200
    with guarded.get("/static/css/page.css") as r:
        assert r.status_code == 200


def test_loopback_needs_no_token(client):
    assert client.get("/api/sequences").status_code == 200
    assert is_loopback("127.0.0.1") and is_loopback("::1") and is_loopback("localhost")
    assert not is_loopback("0.0.0.0") and not is_loopback("192.168.1.5")


def _serve_output(args, data, tmp_path):
    latte = Path(sys.executable).with_name("latte")
    process = subprocess.Popen([str(latte), "serve", "--data", str(data), "--annotations", str(tmp_path / "a"),
                                "--port", "0", *args], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        for line in process.stdout:
            if "open " in line or "latte:" in line:
                return line
        return ""
    finally:
        process.terminate()
        process.wait(timeout=30)
        process.stdout.close()


def test_serve_beyond_loopback_makes_and_prints_a_token(synthetic_root, tmp_path):
    line = _serve_output(["--host", "0.0.0.0"], synthetic_root, tmp_path)
    assert re.search(r"open http://0\.0\.0\.0:\d+/\?token=[A-Za-z0-9_-]{32}", line), line
    line = _serve_output(["--host", "0.0.0.0", "--token", "short"], synthetic_root, tmp_path)
    assert "at least 16 characters" in line
    line = _serve_output([], synthetic_root, tmp_path)  # loopback: none
    assert "?token=" not in line and "open http://127.0.0.1:" in line


def test_a_rebound_host_name_and_a_cross_origin_write_are_refused(client):
    """DNS rebinding: a page of attacker.example rebinds its name to 127.0.0.1 and sends the writes from
    there (Host and Origin its own); the loopback server without a token wrote the frame."""
    box = {"id": "x", "label": "Car", "center": [12.0, 1.0, -0.9], "size": [4.0, 1.7, 1.5], "yaw": 0.0}
    port = client.server.port
    evil = {"Host": f"attacker.example:{port}", "Origin": f"http://attacker.example:{port}"}
    r = client.put(f"{BASE}/annotation", json={"revision": 0, "boxes": [box]}, headers=evil)
    assert r.status_code == 403 and r.get_json()["error"] == "host_not_allowed"
    assert client.get(f"{BASE}/points", headers={"Host": "attacker.example"}).status_code == 403
    # Our own name, but the write comes from another site's page:
    r = client.put(f"{BASE}/annotation", json={"revision": 0, "boxes": [box]},
                   headers={"Origin": "http://attacker.example"})
    assert r.status_code == 403 and r.get_json()["error"] == "cross_origin"
    assert client.get(f"{BASE}/annotation").get_json()["revision"] == 0  # nothing written
    for host in (f"127.0.0.1:{port}", f"localhost:{port}", f"[::1]:{port}"):
        assert client.get("/api/sequences", headers={"Host": host}).status_code == 200, host
    same = {"Origin": f"http://127.0.0.1:{port}"}  # the page itself
    assert client.put(f"{BASE}/annotation", json={"revision": 0, "boxes": [box]}, headers=same).status_code == 200


def test_a_named_host_is_answered(synthetic_root, tmp_path):
    app = create_app({"DATA_DIR": str(synthetic_root), "ANNOTATIONS_DIR": str(tmp_path / "ann"),
                      "ALLOWED_HOSTS": ["lab-box.local"], "ACCESS_TOKEN": TOKEN, "TESTING": True})
    guarded = app.test_client()
    bearer = {"Authorization": f"Bearer {TOKEN}"}
    assert guarded.get("/api/sequences", headers={**bearer, "Host": "lab-box.local:5000"}).status_code == 200
    assert guarded.get("/api/sequences", headers={**bearer, "Host": "other.local:5000"}).status_code == 403
