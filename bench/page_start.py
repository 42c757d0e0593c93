"""The page's first start as a newcomer meets it (issue 34): ``latte demo`` started fresh, a browser
with nothing cached opening http://127.0.0.1:PORT/, timed to the first frame drawn with its points.

    python bench/page_start.py [--runs 5]

Each run starts its own ``latte demo`` process on the repository's demo data (a fresh server: no
frame in its cache, the compiled kernels from numba's cache as after ``make install``) and waits until
it answers; then a new Chromium context (empty HTTP cache, software WebGL) navigates to the page.
Printed: the median over the runs of navigation -> first rendered frame (``timings.firstRender``,
performance.now() since navigation started; target <= 1000 ms on a quiet machine), and of the
server start itself (process start -> first answer), which the newcomer waits for before the page.
"""

from __future__ import annotations

import argparse
import socket
import statistics
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

from common import REPO, figure

ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--no-first-run", "--use-gl=angle",
        "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait(url: str, timeout: float = 120.0) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            with urllib.request.urlopen(url, timeout=2):
                return
        except OSError:
            time.sleep(0.05)
    raise RuntimeError(f"{url} did not answer in {timeout:.0f} s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args()
    from playwright.sync_api import sync_playwright

    latte = Path(sys.executable).parent / "latte"
    first, starts = [], []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=ARGS)
        for _ in range(args.runs):
            port = _free_port()
            with tempfile.TemporaryDirectory() as annotations:
                began = time.monotonic()
                server = subprocess.Popen([str(latte), "demo", "--host", "127.0.0.1", "--port", str(port),
                                           "--annotations", annotations], cwd=REPO,
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                try:
                    url = f"http://127.0.0.1:{port}/"
                    _wait(url + "api/sequences")
                    starts.append((time.monotonic() - began) * 1000)
                    # bypass_csp: the bench reads the page's timings through an evaluation
                    context = browser.new_context(viewport={"width": 1600, "height": 900}, bypass_csp=True)
                    context.add_init_script("localStorage.setItem('latte.userAsked', '1')")
                    page = context.new_page()
                    page.goto(url)
                    page.wait_for_function("window.latte && window.latte.timings.firstRender", timeout=60000)
                    first.append(page.evaluate("window.latte.timings.firstRender"))
                    context.close()
                finally:
                    server.terminate()
                    server.wait(timeout=30)
        browser.close()
    print(f"latte demo, first visit: navigation -> first rendered frame {statistics.median(first):.0f} ms median "
          f"over {len(first)} runs (min {min(first):.0f}, max {max(first):.0f}; target 1000)")
    print(f"  the server's start (process -> first answer): {statistics.median(starts):.0f} ms median")
    figure("first render", round(statistics.median(first)), "ms", 1000)
    figure("server start", round(statistics.median(starts)), "ms")


if __name__ == "__main__":
    main()
