"""Cost with the recording's length: a 20,000-frame drive against a 30-frame one.

    python bench/bench_long_drive.py [--frames 20000] [--runs 5]

Both drives are KITTI raw layouts whose frames are symbolic links to the real raw
drive's scans and images (so every frame is a real ~120k-point frame).  Printed:

- the page in headless Chromium (software WebGL): `N` (next frame) until the next
  frame is drawn, and Ctrl+S until the save is acknowledged, medians;
- ``GET /api/sequences`` with every frame of the long drive saved (the store's
  revision log, then warm), median.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import threading
import time
from pathlib import Path

from common import real_frames
from werkzeug.serving import WSGIRequestHandler, make_server

ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--no-first-run", "--use-gl=angle",
        "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]


class QuietHandler(WSGIRequestHandler):
    def log_request(self, *args, **kwargs):
        pass


def make_drive(root: Path, frames: int, source) -> str:
    """A raw drive of ``frames`` frames linking to the real drive's files, cycling through them."""
    date = root / "2011_09_26"
    drive = date / "2011_09_26_drive_9999_sync"
    (drive / "velodyne_points" / "data").mkdir(parents=True)
    (drive / "image_02" / "data").mkdir(parents=True)
    for name in ("calib_cam_to_cam.txt", "calib_velo_to_cam.txt", "calib_imu_to_velo.txt"):
        os.symlink(source[0].calib[0].parent / name, date / name)
    for k in range(frames):
        ref = source[k % len(source)]
        os.symlink(ref.velodyne, drive / "velodyne_points" / "data" / f"{k:010d}.bin")
        os.symlink(ref.image, drive / "image_02" / "data" / f"{k:010d}.png")
    return drive.name


def _page_figures(url: str, seq: str, runs: int) -> tuple[float, float]:
    from playwright.sync_api import sync_playwright

    nexts, saves = [], []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=ARGS)
        page = browser.new_page(viewport={"width": 1600, "height": 900}, bypass_csp=True)  # its waits evaluate strings
        page.goto(f"{url}/?seq={seq}&frame={5:010d}")
        page.wait_for_function("window.latte && window.latte.timings.firstRender", timeout=120000)
        page.evaluate("window.latte.viewer.addEventListener('rendered', () => { window.drawnAt = performance.now(); })")
        for _ in range(runs):
            frame = page.evaluate("window.latte.editor.frame")
            started = page.evaluate("performance.now()")
            page.keyboard.press("n")
            page.wait_for_function(f"window.latte.editor.frame !== '{frame}' && window.drawnAt > {started}",
                                   timeout=60000)
            nexts.append(page.evaluate("window.drawnAt") - started)
            page.evaluate("window.latte.editor.markDirty()")  # something to save
            started = page.evaluate("performance.now()")
            page.keyboard.press("Control+s")
            page.wait_for_function("!window.latte.editor.dirty", timeout=60000)
            saves.append(page.evaluate("performance.now()") - started)
        browser.close()
    return statistics.median(nexts), statistics.median(saves)


def _serve(data: Path, annotations: Path):
    from app import create_app

    app = create_app({"DATA_DIR": str(data), "ANNOTATIONS_DIR": str(annotations)})
    server = make_server("127.0.0.1", 0, app, threaded=True, request_handler=QuietHandler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return app, server, f"http://127.0.0.1:{server.server_port}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=20000)
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args()
    source = [r for s, r in real_frames() if s.layout == "kitti_raw"]
    if not source:
        print("(no real KITTI raw frames found)")
        return
    print(f"the recording's length: {args.frames} frames against 30 (links to the real raw drive's frames)")
    with tempfile.TemporaryDirectory() as tmp:
        figures = {}
        for frames in (30, args.frames):
            root = Path(tmp) / f"d{frames}"
            seq = make_drive(root, frames, source)
            app, server, url = _serve(root, Path(tmp) / f"a{frames}")
            figures[frames] = _page_figures(url, seq, args.runs)
            server.shutdown()
        for label, k in (("next frame (N -> drawn)", 0), ("save (Ctrl+S -> acknowledged)", 1)):
            short, long = figures[30][k], figures[args.frames][k]
            print(f"  page: {label:<32} 30 frames {short:7.1f} ms, {args.frames} frames {long:7.1f} ms "
                  f"({long / short:.2f}x; target <= 1.3x)")
        # Every frame of the long drive saved once: files as the store writes them, then its log read.
        ann = Path(tmp) / "saved"
        seq = "2011_09_26_drive_9999_sync"
        (ann / seq).mkdir(parents=True)
        for k in range(args.frames):
            frame = f"{k:010d}"
            (ann / seq / f"{frame}.json").write_text(json.dumps({"sequence": seq, "frame": frame, "revision": 1,
                                                                 "boxes": [], "dontcare": []}))
        app, server, url = _serve(Path(tmp) / f"d{args.frames}", ann)
        client = app.test_client()
        start = time.perf_counter()
        assert client.get("/api/sequences").status_code == 200
        first = (time.perf_counter() - start) * 1000
        warm = []
        for _ in range(args.runs):
            start = time.perf_counter()
            body = client.get("/api/sequences").get_json()
            warm.append((time.perf_counter() - start) * 1000)
        saved = sum(1 for s in body["sequences"] for r in s["revisions"].values() if r > 0)
        server.shutdown()
        print(f"  GET /api/sequences, {saved} saved frames: first {first:.1f} ms (no revision log yet: built "
              f"from the frames once), then {statistics.median(warm):.1f} ms median (target <= 50)")


if __name__ == "__main__":
    main()
