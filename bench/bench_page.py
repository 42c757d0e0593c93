"""The page in headless Chromium: navigation to first rendered frame, a-click to box drawn, and a
2 s handle drag on a frame of 30 boxes (frame times, JS heap before and after 100 drags).

    python bench/bench_page.py [--runs 7]

A real ~120k-point KITTI raw frame served by the app on 127.0.0.1; Debian's
Chromium with software WebGL (SwiftShader, as on a machine without a GPU).
"First render" is performance.now() at the first frame drawn after the points
arrived, i.e. milliseconds since navigation started.  Cold: the server reads the
scan and removes the ground on that request; warm: the frame is in its cache.
"""

from __future__ import annotations

import argparse
import math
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
            cold, warm, clicks, drag = [], [], [], None
            for run in range(args.runs):
                frame = seq.frames[run].frame_id  # a new frame each run: cold on the server
                for target in (cold, warm):
                    context = browser.new_context(viewport={"width": 1600, "height": 900}, bypass_csp=True)
                    page = context.new_page()
                    page.goto(f"{url}/?seq={seq.id}&frame={frame}")
                    page.wait_for_function("window.latte && window.latte.timings.firstRender", timeout=60000)
                    target.append(page.evaluate("window.latte.timings.firstRender"))
                    if target is warm:
                        clicks.append(_a_click(page))
                        if drag is None:
                            drag = _drag_figures(context, page)
                    context.close()
            browser.close()
        server.shutdown()
    n = int(statistics.median([len(r.velodyne.read_bytes()) // 16 for _, r in frames[: args.runs]]))
    print(f"page in headless Chromium (software WebGL), real KITTI raw frames (~{n} points), {args.runs} runs")
    print(f"  navigation -> first rendered frame, cold server cache   {statistics.median(cold):8.1f} ms median")
    print(f"  navigation -> first rendered frame, warm server cache   {statistics.median(warm):8.1f} ms median")
    if drag:
        print(f"  2 s handle drag, 30 boxes: frame time {drag['median']:.1f} ms median, {drag['p95']:.1f} ms p95 "
              f"({drag['frames']} frames)")
        print(f"  JS heap after GC: {drag['before'] / 1e6:.2f} MB before 100 drags, {drag['after'] / 1e6:.2f} MB "
              f"after ({(drag['after'] - drag['before']) / 1e3:+.0f} kB, {drag['steps']} undo steps kept), "
              f"{drag['cleared'] / 1e6:.2f} MB with the undo history cleared "
              f"({(drag['cleared'] - drag['before']) / 1e3:+.0f} kB)")
    answered = [c for c in clicks if c is not None]
    if answered:
        print(f"  a-click -> box drawn                                     {statistics.median(answered):8.1f} ms median"
              f" ({len(answered)} of {len(clicks)} clicks found an object)")


def _drag_figures(context, page) -> dict:
    """30 boxes on the frame, the first selected; a 2 s drag of its length handle (frame times), then
    100 more drags, the JS heap measured after a garbage collection before and after them."""
    page.evaluate("""() => {
        const e = window.latte.editor;
        const boxes = [];
        for (let k = 0; k < 30; k++) boxes.push({id: `b${k}`, track_id: k, label: 'Car', source: 'oneclick',
            verified: false, attributes: {}, center: [8 + 3 * (k % 6), -6 + 3 * Math.floor(k / 6), -0.9],
            size: [2.5, 1.6, 1.5], yaw: 0});
        e.replaceAll(boxes);
        e.select('b0');
        window.latte.viewer.frameBox(e.box('b0'));
    }""")
    page.wait_for_timeout(200)
    cdp = context.new_cdp_session(page)

    def heap() -> float:
        cdp.send("HeapProfiler.collectGarbage")
        return cdp.send("Runtime.getHeapUsage")["usedSize"]

    def one_drag(moves: int, pause_ms: int = 0) -> None:
        handle = page.evaluate("""() => {
            const h = window.latte.viewer.boxes.handles.children.find(m => m.userData.handle === '+l');
            return window.latte.viewer.projectToScreen([h.position.x, h.position.y, h.position.z]);
        }""")
        page.mouse.move(handle["x"], handle["y"])
        page.mouse.down()
        for k in range(moves):
            page.mouse.move(handle["x"] + 40 * math.sin(k / 8), handle["y"])  # out and back: the box returns
            if pause_ms:
                page.wait_for_timeout(pause_ms)
        page.mouse.up()

    page.evaluate("""() => { window.frameTimes = []; let last = performance.now();
        const tick = (t) => { window.frameTimes.push(t - last); last = t; if (window.frameTimes.length < 100000)
            window.dragFrame = requestAnimationFrame(tick); }; window.dragFrame = requestAnimationFrame(tick); }""")
    one_drag(120, 16)  # about 2 s
    times = page.evaluate("(() => { cancelAnimationFrame(window.dragFrame); return window.frameTimes.slice(2); })()")
    before = heap()
    for _ in range(100):
        one_drag(10)
    after = heap()
    undo_steps = page.evaluate("window.latte.editor.history.undos.length")
    page.evaluate("window.latte.editor.history.clear()")
    cleared = heap()
    return {"median": statistics.median(times), "p95": float(sorted(times)[int(0.95 * (len(times) - 1))]),
            "frames": len(times), "before": before, "after": after, "cleared": cleared, "steps": undo_steps}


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
