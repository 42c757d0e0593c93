"""The server under load: 8 clients on loopback doing one-click, points and racing saves.

    python bench/bench_server.py [--seconds 30] [--clients 8]

Each server runs as `latte serve` does (a process of its own, on a synthetic recording):
the production server (waitress), the same with an access token (every request carries
it), then Flask's development server (`--dev`).  Every
client loops: GET the frame's points, POST a one-click, GET the annotation and PUT it back
with one box changed (all clients race for the same frame, so many saves are stale: 409).
Printed: requests a second, p50 and p99 latency, the saves answered 200 and 409, any other
answer, and whether the frame on disk is the last save answered 200.
"""

from __future__ import annotations

import argparse
import http.client
import json
import os
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from common import REPO  # noqa: F401  (puts the repository on the path)

from latte.store import AnnotationStore
from latte.synthetic import make_sequence, write_raw_sequence

LATTE = Path(sys.executable).with_name("latte")


TOKEN = "bench-access-token-0123456789"


def _start(data: Path, annotations: Path, dev: bool, token: bool = False) -> tuple[subprocess.Popen, str]:
    cmd = [str(LATTE), "serve", "--data", str(data), "--annotations", str(annotations), "--port", "0"]
    if token:
        cmd += ["--token", TOKEN]
    if dev:  # the development server prints no chosen port: take a free one
        import socket

        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        cmd[-1] = str(port)
        cmd.append("--dev")
    process = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                               start_new_session=True)
    while True:
        line = process.stdout.readline()
        if not line:
            raise SystemExit("the server did not start")
        found = re.search(r"open (http://127\.0\.0\.1:\d+)/", line)
        if found:
            threading.Thread(target=process.stdout.read, daemon=True).start()
            url = found.group(1)
            break
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:  # the development server listens a moment after it prints
        try:
            conn = http.client.HTTPConnection(url.removeprefix("http://"), timeout=5)
            conn.request("GET", "/static/css/page.css")
            conn.getresponse().read()
            conn.close()
            return process, url
        except OSError:
            time.sleep(0.2)
    raise SystemExit("the server does not answer")


def _load(url: str, seq: str, frame: str, seconds: float, clients: int, token: bool = False) -> dict:
    latencies: list[float] = []
    counts = {"200": 0, "409": 0, "other": 0, "saves_200": 0, "saves_409": 0}
    acknowledged: list[tuple[int, str]] = []
    lock = threading.Lock()
    end = time.monotonic() + seconds
    base = f"/api/frames/{seq}/{frame}"

    def client(n: int) -> None:
        conn = http.client.HTTPConnection(url.removeprefix("http://"), timeout=60)

        def call(method, path, body=None):
            data = json.dumps(body).encode() if body is not None else None
            start = time.perf_counter()
            headers = {"Content-Type": "application/json"} if data else {}
            if token:
                headers["Authorization"] = f"Bearer {TOKEN}"
            conn.request(method, path, body=data, headers=headers)
            response = conn.getresponse()
            payload = response.read()
            with lock:
                latencies.append(time.perf_counter() - start)
                key = str(response.status) if response.status in (200, 409) else "other"
                if response.status == 422:  # a one-click on nothing is an answer, not an error
                    key = "200"
                counts[key] += 1
            return response.status, payload

        k = 0
        while time.monotonic() < end:
            k += 1
            call("GET", f"{base}/points")
            call("POST", f"{base}/oneclick", {"point": [10.0 + (k % 5) * 0.3, 0.0, -1.0]})
            _, raw = call("GET", f"{base}/annotation")
            current = json.loads(raw)
            box = {"id": f"c{n}-{k}", "label": "Car", "center": [10.0, 0.0, -1.0], "size": [4.0, 1.8, 1.5],
                   "yaw": 0.0}
            status, raw = call("PUT", f"{base}/annotation", {"revision": current["revision"], "boxes": [box]})
            with lock:
                if status == 200:
                    counts["saves_200"] += 1
                    acknowledged.append((json.loads(raw)["revision"], box["id"]))
                elif status == 409:
                    counts["saves_409"] += 1
        conn.close()

    threads = [threading.Thread(target=client, args=(n,)) for n in range(clients)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    latencies.sort()
    return {"requests": len(latencies), "p50": statistics.median(latencies) * 1000,
            "p99": latencies[int(0.99 * (len(latencies) - 1))] * 1000, "counts": counts,
            "last": max(acknowledged) if acknowledged else None,
            "revisions_ok": sorted(r for r, _ in acknowledged) == list(range(1, len(acknowledged) + 1))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--clients", type=int, default=8)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "data"
        write_raw_sequence(make_sequence(seed=1, n_frames=2), data, date="2000_01_01", drive=1)
        seq, frame = "2000_01_01_drive_0001_sync", "0000000000"
        print(f"{args.clients} clients, {args.seconds:.0f} s on loopback: points, one-click, read and save "
              "(racing) in a loop")
        for name, dev, token in (("production (waitress)", False, False),
                                 ("production, with the token", False, True),
                                 ("development (Flask, --dev)", True, False)):
            annotations = Path(tmp) / f"annotations-{dev}-{token}"
            process, url = _start(data, annotations, dev, token)
            try:
                r = _load(url, seq, frame, args.seconds, args.clients, token)
            finally:
                os.killpg(process.pid, signal.SIGTERM)
                process.wait(timeout=60)
            saved = AnnotationStore(annotations).load(seq, frame)
            last_ok = r["last"] is not None and (saved.revision, saved.boxes[0].id) == r["last"]
            c = r["counts"]
            print(f"  {name:<28} {r['requests']:>6} requests ({r['requests'] / args.seconds:.0f}/s), "
                  f"p50 {r['p50']:.1f} ms, p99 {r['p99']:.1f} ms; saves {c['saves_200']} answered 200, "
                  f"{c['saves_409']} 409; other answers {c['other']}; revisions gap-free {r['revisions_ok']}; "
                  f"on disk = last acknowledged save: {last_ok}")


if __name__ == "__main__":
    main()
