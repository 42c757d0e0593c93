"""A real server on an ephemeral port and Debian's Chromium driven by Playwright.

A failing test leaves a screenshot in ``test-artifacts/``.
"""

from __future__ import annotations

import shutil
import threading
from pathlib import Path

import pytest

from latte.synthetic import make_sequence, write_raw_sequence

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--no-first-run", "--use-gl=angle",
        "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]
ARTIFACTS = Path(__file__).resolve().parents[2] / "test-artifacts"


@pytest.fixture(scope="session")
def browser():
    if not Path(CHROMIUM).exists():
        pytest.skip(f"{CHROMIUM} not installed (apt-get install chromium)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS, headless=True)
        yield browser
        browser.close()


@pytest.fixture(scope="session")
def page_data(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("pagedata")
    write_raw_sequence(make_sequence(seed=1, n_frames=3), root, date="2000_01_01", drive=1)
    return root


@pytest.fixture()
def serve(tmp_path):
    """Start the production server (waitress, as `latte serve` runs it) on a recording folder:
    ``serve(data_dir) -> {url, annotations, app}``."""
    from app import create_app
    from app.server import Server

    running = []

    def start(data: Path, **config) -> dict:
        annotations = tmp_path / f"annotations{len(running)}"
        app = create_app({"DATA_DIR": str(data), "ANNOTATIONS_DIR": str(annotations), **config})
        srv = Server(app, "127.0.0.1", 0)
        thread = threading.Thread(target=srv.serve_forever, daemon=True)
        thread.start()
        running.append((srv, thread))
        return {"url": srv.url, "annotations": annotations, "app": app}

    yield start
    for srv, thread in running:
        srv.shutdown()
        thread.join(timeout=30)


@pytest.fixture()
def server(page_data, serve):
    return serve(page_data)


@pytest.fixture()
def viewport():
    return {"width": 1600, "height": 900}


@pytest.fixture()
def page(browser, request, viewport):
    # The tests reach into the page with Playwright's evaluations, which the page's Content-Security-
    # Policy (no eval) would refuse; test_csp.py loads the page with the policy enforced.
    context = browser.new_context(viewport=viewport, bypass_csp=True)
    if request.node.get_closest_marker("ask_name") is None:
        # A browser that was asked for the annotator's name once already (the dialog's own tests are
        # marked ask_name and meet it as a newcomer does).
        context.add_init_script("localStorage.setItem('latte.userAsked', '1')")
    page = context.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    page.on("console", lambda msg: errors.append(msg.text) if msg.type == "error" else None)
    page.errors = errors
    yield page
    if request.node.rep_call.failed if hasattr(request.node, "rep_call") else False:
        ARTIFACTS.mkdir(exist_ok=True)
        page.screenshot(path=str(ARTIFACTS / f"{request.node.name}.png"))
    context.close()


@pytest.hookimpl(hookwrapper=True, tryfirst=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    setattr(item, f"rep_{report.when}", report)


def clear_artifacts():
    shutil.rmtree(ARTIFACTS, ignore_errors=True)
