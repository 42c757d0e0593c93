"""Point labels (issue 36): the first pass, the painted labels' size on disk, and painting's frame rate.

    python bench/point_labels.py [--strokes 5]

First pass: each real KITTI object frame with its label_2 boxes (imported), ``latte.point_labels.first_pass``
timed (median of 5 runs a frame; target <= 50 ms).  On disk: one frame with every non-ground point painted
by hand (the most a frame can hold), and one with a fifth of them, as the store writes them (target <=
100 KB).  Painting: a real ~120k-point KITTI raw frame in headless Chromium with software WebGL, the
brush on (L), strokes of 60 mouse moves across the view, then the same on the drive's stretch (W: its 30
scans' static world, about 330k points); the frame time of each move (pointer event to
the frame drawn, through requestAnimationFrame), median and p95 over the strokes (target >= 30 frames a
second, i.e. <= 33 ms).
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import threading
import time

import numpy as np
from common import figure, real_frames

from latte.exchange import import_sequence
from latte.frame import read_frame
from latte.point_labels import PaintedLabels, first_pass
from latte.store import AnnotationStore

ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--use-gl=angle", "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader"]


def _first_pass(tmp: str) -> None:
    frames = [(s, r) for s, r in real_frames() if s.layout == "kitti_object" and r.label is not None and r.image]
    if not frames:
        print("(no real KITTI object frames)")
        return
    seq = frames[0][0]
    from latte.dataset import Dataset

    dataset = Dataset.discover(seq.root)
    [only] = dataset.sequences.values()
    store = AnnotationStore(f"{tmp}/fp")
    import_sequence(dataset, store, only.id, "kitti")
    times, boxes = [], []
    for ref in only.frames:
        frame = read_frame(ref.velodyne)
        saved = store.load(only.id, ref.frame_id).boxes
        runs = []
        for _ in range(5):
            start = time.perf_counter()
            first_pass(frame.points, frame.ground, saved)
            runs.append((time.perf_counter() - start) * 1000)
        times.append(statistics.median(runs))
        boxes.append(len(saved))
    print(f"first pass: {statistics.median(times):.1f} ms median a frame over {len(times)} KITTI frames "
          f"(max {max(times):.1f}; {int(np.median(boxes))} boxes a frame; target 50)")
    figure("first pass", round(statistics.median(times), 1), "ms", 50)
    ref = only.frames[0]
    frame = read_frame(ref.velodyne)
    rng = np.random.default_rng(0)
    for share, name in ((1.0, "every non-ground point"), (0.2, "a fifth of them")):
        idx = np.flatnonzero(~frame.ground)
        idx = np.sort(rng.choice(idx, int(len(idx) * share), replace=False))
        labels = rng.choice([50, 70, 72, 80], len(idx))  # runs of one class, as strokes leave them
        labels = np.repeat(labels[:: 50], 50)[: len(idx)]
        store.save(only.id, ref.frame_id, store.load(only.id, ref.frame_id).revision, list(store.load(
            only.id, ref.frame_id).boxes), painted=PaintedLabels(idx, labels, np.zeros(len(idx))))
        ann = store.load(only.id, ref.frame_id)
        size = (store.root / only.id / "labels" / ref.frame_id / f"{ann.painted}.npz").stat().st_size
        print(f"painted labels on disk, {name} of {ref.frame_id} ({len(idx):,} of {len(frame.points):,}): "
              f"{size / 1000:.1f} KB (target 100)")
        figure(f"on disk, {name}", round(size / 1000, 1), "KB", 100)


def _painting(tmp: str, strokes: int, world: bool = False) -> None:
    from playwright.sync_api import sync_playwright
    from werkzeug.serving import WSGIRequestHandler, make_server

    class Quiet(WSGIRequestHandler):
        def log_request(self, *args, **kwargs):  # figures, not access logs
            pass

    from app import create_app

    frames = [(s, r) for s, r in real_frames() if s.layout == "kitti_raw"]
    if not frames:
        print("(no real KITTI raw frames)")
        return
    seq, ref = frames[0]
    app = create_app({"DATA_DIR": str(seq.root), "ANNOTATIONS_DIR": f"{tmp}/paint{'-world' if world else ''}"})
    server = make_server("127.0.0.1", 0, app, threaded=True, request_handler=Quiet)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=ARGS)
        context = browser.new_context(viewport={"width": 1600, "height": 900}, bypass_csp=True)
        context.add_init_script("localStorage.setItem('latte.userAsked', '1')")
        page = context.new_page()
        page.goto(f"http://127.0.0.1:{server.server_port}/?seq={seq.id}&frame={ref.frame_id}")
        page.wait_for_function("window.latte && window.latte.timings.firstRender", timeout=60000)
        page.locator("#viewer canvas").focus()
        page.keyboard.press("l")
        page.wait_for_function("window.latte.viewer.painting && window.latte.viewer.labelColours", timeout=30000)
        for _ in range(60 if world else 0):  # W until the poses are there and the stretch is shown
            page.keyboard.press("w")
            try:
                page.wait_for_function("window.latte.world.active", timeout=5000)
                break
            except Exception:  # noqa: BLE001 - the poses still computing: W again
                page.wait_for_timeout(1000)
        page.evaluate("""() => { window.paintTimes = []; const v = window.latte.viewer;
            v.addEventListener('paintmove', () => { const t = performance.now();
              requestAnimationFrame(() => requestAnimationFrame(
                () => window.paintTimes.push(performance.now() - t))); }); }""")
        box = page.locator("#viewer canvas").bounding_box()
        for s in range(strokes):
            y = box["y"] + box["height"] * (0.35 + 0.1 * s)
            page.mouse.move(box["x"] + box["width"] * 0.2, y)
            page.mouse.down()
            for k in range(60):
                page.mouse.move(box["x"] + box["width"] * (0.2 + 0.6 * k / 59), y)
            page.mouse.up()
        page.wait_for_timeout(300)
        times = page.evaluate("window.paintTimes")
        n = page.evaluate("window.latte.viewer.count")
        painted = page.evaluate("(window.latte.world.target ?? window.latte.editor).painted.size")
        browser.close()
    server.shutdown()
    times.sort()
    median = statistics.median(times)
    p95 = times[int(0.95 * (len(times) - 1))]
    what = "stretch's static world (30 scans)" if world else "frame"
    print(f"painting a {n:,}-point real {what} (software WebGL): {median:.1f} ms median a move, {p95:.1f} ms p95 "
          f"({1000 / median:.0f} frames a second; {len(times)} moves, {painted:,} points painted; target 33 ms)")
    figure(f"paint frame time{', world' if world else ''}", round(median, 1), "ms", 33)
    figure(f"paint frame time p95{', world' if world else ''}", round(p95, 1), "ms")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--strokes", type=int, default=5)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        _first_pass(tmp)
        _painting(tmp, args.strokes)
        _painting(tmp, args.strokes, world=True)


if __name__ == "__main__":
    main()
