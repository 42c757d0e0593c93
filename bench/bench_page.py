"""The page in headless Chromium: navigation to first rendered frame, and a-click to box drawn.

    python bench/bench_page.py [--runs 7]

A real ~120k-point KITTI raw frame served by the app on 127.0.0.1; Debian's
Chromium with software WebGL (SwiftShader, as on a machine without a GPU).
"First render" is performance.now() at the first frame drawn after the points
arrived, i.e. milliseconds since navigation started.  Cold: the server reads the
scan and removes the ground on that request; warm: the frame is in its cache.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import threading

from common import KITTI_DATA, real_frames
from werkzeug.serving import WSGIRequestHandler, make_server


class QuietHandler(WSGIRequestHandler):
    def log_request(self, *args, **kwargs):  # the bench prints figures, not access logs
        pass

ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--no-first-run", "--use-gl=angle",
        "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=7)
    args = parser.parse_args()
    from playwright.sync_api import sync_playwright

    from app import create_app

    frames = [(s, r) for s, r in real_frames() if s.layout == "kitti_raw"]
    if not frames:
        print(f"(no real KITTI raw frames under {KITTI_DATA})")
        return
    seq = frames[0][0]
    with tempfile.TemporaryDirectory() as tmp:
        app = create_app({"DATA_DIR": str(seq.root), "ANNOTATIONS_DIR": tmp, "FRAME_CACHE_SIZE": 2})
        server = make_server("127.0.0.1", 0, app, threaded=True, request_handler=QuietHandler)
        threading.Thread(target=server.serve_forever, daemon=True).start()
        url = f"http://127.0.0.1:{server.server_port}"
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=ARGS)
            cold, warm, clicks = [], [], []
            for run in range(args.runs):
                frame = seq.frames[run].frame_id  # a new frame each run: cold on the server
                for target in (cold, warm):
                    context = browser.new_context(viewport={"width": 1600, "height": 900})
                    page = context.new_page()
                    page.goto(f"{url}/?seq={seq.id}&frame={frame}")
                    page.wait_for_function("window.latte && window.latte.timings.firstRender", timeout=60000)
                    target.append(page.evaluate("window.latte.timings.firstRender"))
                    if target is warm:
                        clicks.append(_a_click(page))
                    context.close()
            browser.close()
        server.shutdown()
    n = int(statistics.median([len(r.velodyne.read_bytes()) // 16 for _, r in frames[: args.runs]]))
    print(f"page in headless Chromium (software WebGL), real KITTI raw frames (~{n} points), {args.runs} runs")
    print(f"  navigation -> first rendered frame, cold server cache   {statistics.median(cold):8.1f} ms median")
    print(f"  navigation -> first rendered frame, warm server cache   {statistics.median(warm):8.1f} ms median")
    answered = [c for c in clicks if c is not None]
    if answered:
        print(f"  a-click -> box drawn                                     {statistics.median(answered):8.1f} ms median"
              f" ({len(answered)} of {len(clicks)} clicks found an object)")


def _a_click(page) -> float | None:
    """Hold a and click the non-ground point nearest to 10 m ahead; return click -> box drawn (ms)."""
    target = page.evaluate("""() => {
        const v = window.latte.viewer, p = v.points, g = v.ground;
        let best = -1, bestD = Infinity;
        for (let k = 0; k < v.count; k++) {
            if (g[k]) continue;
            const dx = p[4*k] - 10, dy = p[4*k+1], dz = p[4*k+2] + 0.8;
            const d = dx*dx + dy*dy + dz*dz;
            if (d < bestD) { bestD = d; best = k; }
        }
        const xyz = [p[4*best], p[4*best+1], p[4*best+2]];
        v.frameBox({center: xyz, size: [4, 2, 1.5], yaw: 0});
        return xyz;
    }""")
    page.wait_for_timeout(100)
    screen = page.evaluate("p => window.latte.viewer.projectToScreen(p)", target)
    page.keyboard.down("a")
    page.mouse.click(screen["x"], screen["y"])
    page.keyboard.up("a")
    try:
        page.wait_for_function("window.latte.timings.oneClickDrawn", timeout=5000)
    except Exception:  # noqa: BLE001  no object there: reported, not timed
        return None
    return page.evaluate("window.latte.timings.oneClickDrawn")


if __name__ == "__main__":
    main()
