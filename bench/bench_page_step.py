"""N in the page: from the key to the boxes drawn on the next frame, 20 boxes tracked into it.

    python bench/bench_page_step.py [--runs 5] [--look 1.5]

The real KITTI raw drive served by the app on 127.0.0.1, Debian's Chromium with software WebGL.
Each run starts a fresh server and annotations folder (the odometry poses computed once before,
as `latte poses` does, in a cache folder they share): frame 0 holds the drive's hand-checked
reference boxes and the nearest other proposals, 20 boxes, verified; the page opens it, the
annotator looks at it for ``--look`` seconds, makes an edit (V twice on a box), then presses N:
frame 0 is saved, and frame 1, saved by nobody, gets frame 0's boxes tracked into it.  Timed: N
pressed -> the tracked boxes drawn on frame 1 (target <= 300 ms, issue 33).
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import threading
from dataclasses import replace
from pathlib import Path

from bench_page import ARGS, QuietHandler
from common import KITTI_DATA, figure
from werkzeug.serving import make_server

from latte.annotation import BoxAnnotation
from latte.dataset import Dataset
from latte.evaluation import RAW_REFERENCE, reference_frames
from latte.frame import SensorCache
from latte.geometry import bev_iou
from latte.proposals import propose
from latte.proposals.config import DEFAULT_PROPOSALS
from latte.store import AnnotationStore

SEQUENCE = "2011_09_26_drive_unknown_sync"


def _frame0_boxes(seq) -> list[BoxAnnotation]:
    frame0 = seq.frames[0]
    refs = reference_frames(RAW_REFERENCE / f"{SEQUENCE}.json")[frame0.frame_id]
    boxes = [BoxAnnotation(f"r{k}", box, label, track_id=k, source="manual", verified=True)
             for k, (label, box) in enumerate(refs)]
    index = SensorCache().read(frame0).index
    # The rules' proposals, every one of them (the learned score's floor would leave too few to fill 20).
    rules = propose(index, config=replace(DEFAULT_PROPOSALS, learned_score=False))
    extra = sorted((p for p in rules if all(bev_iou(p.box, b.box) == 0 for b in boxes)),
                   key=lambda p: float(sum(c * c for c in p.box.center[:2])))
    for p in extra[: 20 - len(boxes)]:
        boxes.append(BoxAnnotation(f"p{len(boxes)}", p.box, p.label or "Misc", track_id=len(boxes), source="manual",
                                   verified=True))
    if len(boxes) != 20:
        raise SystemExit(f"frame 0 gives {len(boxes)} boxes, not 20: nothing measured")
    return boxes


def _serve(annotations: Path, cache: Path):
    from app import create_app

    app = create_app({"DATA_DIR": str(KITTI_DATA), "ANNOTATIONS_DIR": str(annotations), "CACHE_DIR": str(cache)})
    server = make_server("127.0.0.1", 0, app, threaded=True, request_handler=QuietHandler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server, f"http://127.0.0.1:{server.server_port}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--look", type=float, default=1.5, help="seconds on frame 0 before N (default 1.5)")
    args = parser.parse_args()
    from playwright.sync_api import sync_playwright

    dataset = Dataset.discover(KITTI_DATA)
    if SEQUENCE not in dataset.sequences:
        print(f"no {SEQUENCE} under {KITTI_DATA}: nothing measured")
        return
    seq = dataset.sequence(SEQUENCE)
    boxes = _frame0_boxes(seq)
    steps, tracked = [], []
    with tempfile.TemporaryDirectory() as tmp:
        cache = Path(tmp) / "cache"
        from latte.tracking.poses import sequence_poses

        sequence_poses(seq, cache)  # as `latte poses` does, once: every run's server finds them on disk
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=ARGS)
            for run in range(args.runs):
                annotations = Path(tmp) / f"run{run}"
                AnnotationStore(annotations).save(seq.id, seq.frames[0].frame_id, 0, boxes)
                server, url = _serve(annotations, cache)
                context = browser.new_context(viewport={"width": 1600, "height": 900}, bypass_csp=True)
                context.add_init_script("localStorage.setItem('latte.userAsked', '1')")
                page = context.new_page()
                page.goto(f"{url}/?seq={seq.id}&frame={seq.frames[0].frame_id}")
                page.wait_for_function("window.latte && window.latte.timings.firstRender "
                                       "&& window.latte.editor.boxes.length === 20", timeout=60000)
                page.wait_for_timeout(int(args.look * 1000))
                # The annotator's last check of frame 0 (V twice on a box: the frame has an edit to save).
                page.evaluate("window.latte.editor.select(window.latte.editor.boxes[0].id)")
                page.keyboard.press("v")
                page.keyboard.press("v")
                page.keyboard.press("n")
                page.wait_for_function("window.latte.timings.stepDrawn", timeout=60000)
                steps.append(page.evaluate("window.latte.timings.stepDrawn"))
                tracked.append(page.evaluate("window.latte.editor.boxes.length"))
                context.close()
                server.shutdown()
            browser.close()
    ms = statistics.median(steps)
    print(f"page in headless Chromium (software WebGL), real KITTI raw drive, {args.runs} runs, "
          f"{args.look:.1f} s on frame 0 first")
    print(f"  N -> {statistics.median(tracked):.0f} tracked boxes drawn on frame 1 (of 20)  {ms:8.1f} ms median "
          f"(min {min(steps):.0f}, max {max(steps):.0f})   target <= 300")
    figure("n_step_ms", round(ms, 1), "ms", 300)


if __name__ == "__main__":
    main()
