"""The production server as the README starts it (`latte serve`, a process of its own): the API over
real HTTP, bad requests refused with JSON, and SIGTERM in the middle of a stream of saves from
two clients: it exits cleanly and every acknowledged save is on disk."""

from __future__ import annotations

import http.client
import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from latte.store import AnnotationStore
from latte.synthetic import make_sequence, write_raw_sequence

SEQ = "2000_01_01_drive_0004_sync"
FRAME = "0000000000"
LATTE = Path(sys.executable).with_name("latte")


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("served")
    write_raw_sequence(make_sequence(seed=2, n_frames=2), root, date="2000_01_01", drive=4)
    return root


def _start(data: Path, annotations: Path) -> tuple[subprocess.Popen, str]:
    process = subprocess.Popen([str(LATTE), "serve", "--data", str(data), "--annotations", str(annotations),
                                "--port", "0"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    deadline = time.monotonic() + 60
    lines = []
    while time.monotonic() < deadline:
        line = process.stdout.readline()
        lines.append(line)
        found = re.search(r"open (http://127\.0\.0\.1:\d+)/", line)
        if found:
            process.drain = threading.Thread(target=process.stdout.read, daemon=True)  # keep the pipe drained
            process.drain.start()
            return process, found.group(1)
        if process.poll() is not None:
            break
    process.kill()
    process.wait()
    process.stdout.close()
    raise AssertionError("latte serve did not start: " + "".join(lines))


def _request(url: str, method: str, path: str, body=None, raw: bytes | None = None) -> tuple[int, dict, dict]:
    host = url.removeprefix("http://")
    conn = http.client.HTTPConnection(host, timeout=30)
    data = raw if raw is not None else (json.dumps(body).encode() if body is not None else None)
    try:  # closed on every way out: a server going away mid-request leaves no socket open
        conn.request(method, path, body=data, headers={"Content-Type": "application/json"} if data is not None else {})
        response = conn.getresponse()
        payload = response.read()
        headers = dict(response.getheaders())
    finally:
        conn.close()
    try:
        return response.status, json.loads(payload) if payload else {}, headers
    except ValueError:
        return response.status, {"raw": payload[:200]}, headers


def _box(k: int) -> dict:
    return {"id": f"b{k}", "label": "Car", "center": [10.0 + k * 0.01, 0.0, -1.0], "size": [4.0, 1.8, 1.5],
            "yaw": 0.0}


@pytest.fixture()
def served(recording, tmp_path):
    process, url = _start(recording, tmp_path / "annotations")
    yield process, url, tmp_path / "annotations"
    if process.poll() is None:
        process.kill()
    process.wait()
    process.drain.join(timeout=10)
    process.stdout.close()


def test_the_api_over_the_production_server(served):
    process, url, annotations = served
    status, body, headers = _request(url, "GET", "/api/sequences")
    assert status == 200 and body["sequences"][0]["id"] == SEQ
    assert headers.get("Server") == "latte"
    annotation = f"/api/frames/{SEQ}/{FRAME}/annotation"
    assert _request(url, "PUT", annotation, {"revision": 0, "boxes": [_box(1)]})[0] == 200
    status, body, _ = _request(url, "PUT", annotation, {"revision": 0, "boxes": [_box(2)]})
    assert status == 409 and body["error"] == "conflict"  # stale revision: refused
    bad = [(b"{not json", 400), (json.dumps({"revision": 1, "boxes": [{**_box(3), "center": [1, 2]}]}).encode(), 400),
           (b"[" + b"0," * (3 * 1024 * 1024) + b"0]", 413)]
    for raw, expected in bad:
        status, body, _ = _request(url, "PUT", annotation, raw=raw)
        assert status == expected and "error" in body, (status, body)
    assert _request(url, "GET", f"/api/frames/{SEQ}/nope/annotation")[1]["error"] == "not_found"
    saved = AnnotationStore(annotations).load(SEQ, FRAME)
    assert saved.revision == 1 and [b.id for b in saved.boxes] == ["b1"]  # nothing bad changed anything
    status, _, _ = _request(url, "POST", f"/api/frames/{SEQ}/{FRAME}/oneclick", {"point": [10.0, 0.0, -1.0]})
    assert status in (200, 422)


@pytest.mark.skipif(os.name != "posix", reason="SIGTERM")
def test_sigterm_during_saves_loses_nothing_acknowledged(served, recording):
    """Two clients save the same frame as fast as they can (each re-reads on a conflict); SIGTERM
    arrives in the middle: the process exits 0, the frame on disk is the last save answered 200, and
    the server started again goes on from it."""
    process, url, annotations = served
    path = f"/api/frames/{SEQ}/{FRAME}/annotation"
    acknowledged: list[tuple[int, str]] = []  # (revision, box id) of every 200
    lock = threading.Lock()
    stop = threading.Event()

    def client(name: str) -> None:
        k = 0
        while not stop.is_set():
            try:
                _, current, _ = _request(url, "GET", path)
                k += 1
                box = {**_box(0), "id": f"{name}{k}"}
                status, body, _ = _request(url, "PUT", path, {"revision": current["revision"], "boxes": [box]})
            except (OSError, http.client.HTTPException):
                return  # the server went away
            if status == 200:
                with lock:
                    acknowledged.append((body["revision"], box["id"]))
            else:
                assert status == 409, (status, body)

    threads = [threading.Thread(target=client, args=(n,)) for n in ("a", "b")]
    for t in threads:
        t.start()
    time.sleep(1.5)
    process.send_signal(signal.SIGTERM)
    assert process.wait(timeout=60) == 0
    stop.set()
    for t in threads:
        t.join(timeout=30)
    assert len(acknowledged) > 10
    revisions = sorted(r for r, _ in acknowledged)
    assert revisions == list(range(1, len(revisions) + 1))  # unique and gap-free
    saved = AnnotationStore(annotations).load(SEQ, FRAME)
    last = max(acknowledged)
    assert saved.revision == last[0] and [b.id for b in saved.boxes] == [last[1]]
    # restarted on the same annotations, the server answers with that revision and takes the next save
    again, url = _start(recording, annotations)
    try:
        status, body, _ = _request(url, "GET", path)
        assert status == 200 and body["revision"] == last[0] and [b["id"] for b in body["boxes"]] == [last[1]]
        assert _request(url, "PUT", path, {"revision": last[0], "boxes": []})[1]["revision"] == last[0] + 1
    finally:
        again.send_signal(signal.SIGTERM)
        assert again.wait(timeout=60) == 0
        again.drain.join(timeout=10)
        again.stdout.close()
