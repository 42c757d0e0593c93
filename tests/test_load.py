"""Load, bounded, on loopback: 8 clients doing points, one-click and racing saves for a few seconds
against the production server, with the token off and on: no 5xx, every save 200 or 409, revision
numbers unique and gap-free, the frame on disk the last acknowledged save.  (bench/bench_server.py
runs the same for 30 s and prints the rates.)"""

from __future__ import annotations

import http.client
import json
import threading
import time

import pytest
from synthetic_data import SYN_SEQ

from app import create_app
from app.server import Server
from latte.store import AnnotationStore

BASE = f"/api/frames/{SYN_SEQ}/0000000000"


@pytest.mark.parametrize("token", [None, "load-test-token-0123456789"])
def test_eight_clients_racing_lose_nothing(synthetic_root, tmp_path, token):
    app = create_app({"DATA_DIR": str(synthetic_root), "ANNOTATIONS_DIR": str(tmp_path / "ann"),
                      "ACCESS_TOKEN": token})
    server = Server(app, "127.0.0.1", 0)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    statuses, acknowledged, lock = {}, [], threading.Lock()
    end = time.monotonic() + 3.0
    auth = {"Authorization": f"Bearer {token}"} if token else {}

    def client(n: int) -> None:
        conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=60)

        def call(method, path, body=None):
            headers = {**auth, **({"Content-Type": "application/json"} if body is not None else {})}
            conn.request(method, path, body=json.dumps(body) if body is not None else None, headers=headers)
            response = conn.getresponse()
            data = response.read()
            with lock:
                statuses[(method, path.rsplit("/", 1)[-1], response.status)] = \
                    statuses.get((method, path.rsplit("/", 1)[-1], response.status), 0) + 1
            return response.status, data

        k = 0
        while time.monotonic() < end:
            k += 1
            call("GET", f"{BASE}/points")
            call("POST", f"{BASE}/oneclick", {"point": [10.0 + (k % 5) * 0.3, 0.0, -1.0]})
            _, raw = call("GET", f"{BASE}/annotation")
            box = {"id": f"c{n}-{k}", "label": "Car", "center": [10.0, 0.0, -1.0], "size": [4.0, 1.8, 1.5], "yaw": 0.0}
            status, raw = call("PUT", f"{BASE}/annotation", {"revision": json.loads(raw)["revision"], "boxes": [box]})
            if status == 200:
                with lock:
                    acknowledged.append((json.loads(raw)["revision"], box["id"]))
        conn.close()

    clients = [threading.Thread(target=client, args=(n,)) for n in range(8)]
    for t in clients:
        t.start()
    for t in clients:
        t.join()
    server.shutdown()
    thread.join(timeout=30)
    assert not [key for key in statuses if key[2] >= 500], statuses
    assert {status for (method, _, status) in statuses if method == "PUT"} <= {200, 409}
    assert {status for (method, what, status) in statuses if what == "points"} == {200}
    assert len(acknowledged) > 5
    revisions = sorted(r for r, _ in acknowledged)
    assert revisions == list(range(1, len(revisions) + 1))
    saved = AnnotationStore(tmp_path / "ann").load(SYN_SEQ, "0000000000")
    assert (saved.revision, saved.boxes[0].id) == max(acknowledged)
