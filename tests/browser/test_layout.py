"""The page's layout at 1280 x 720 and 1600 x 900: one header row, the box's size fields above the
fold with a 4:3 camera and three cameras, the Frames heading in place over a long object table, the
camera image enlarged on demand.  Screenshots at both sizes go to test-artifacts/."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from pagehelpers import FRAME0, SEQ, _open

from latte.annotation import BoxAnnotation
from latte.geometry import Box3D

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from camera_scenes import sustech_cameras  # noqa: E402

ARTIFACTS = Path(__file__).resolve().parents[2] / "test-artifacts"
SIZES = [{"width": 1280, "height": 720}, {"width": 1600, "height": 900}]


def _bottom(page, selector):
    return page.evaluate(f"document.querySelector({selector!r}).getBoundingClientRect().bottom")


def _one_header_row(page):
    rows = page.evaluate("""() => [...document.querySelectorAll('header > *')].filter((el) => el.offsetParent)
        .map((el) => Math.round(el.getBoundingClientRect().top))""")
    assert max(rows) - min(rows) < 12, rows  # every item on the first row: nothing wrapped
    assert page.evaluate("document.querySelector('header').getBoundingClientRect().height") < 44


@pytest.mark.parametrize("viewport", SIZES)
def test_a_kitti_frame_fits_one_header_row_and_the_image_enlarges(page, server, viewport):
    _open(page, server)
    page.click("#propose")
    page.wait_for_function("window.latte.editor.boxes.length > 0", timeout=30000)
    page.evaluate("window.latte.editor.select(window.latte.editor.boxes[0].id)")
    _one_header_row(page)
    assert _bottom(page, "#boxform [name=h]") <= viewport["height"]  # the size fields above the fold
    ARTIFACTS.mkdir(exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / f"layout_kitti_{viewport['width']}.png"))
    page.click("#camera button.enlarge")
    page.wait_for_function("document.querySelector('#camera .image-wrap').classList.contains('enlarged')")
    width = page.evaluate("document.querySelector('#camera img.camera').getBoundingClientRect().width")
    assert width >= 0.9 * viewport["width"]  # a wide KITTI image: most of the screen's width
    page.screenshot(path=str(ARTIFACTS / f"layout_kitti_enlarged_{viewport['width']}.png"))
    page.click("#camera button.enlarge")
    page.wait_for_function("!document.querySelector('#camera .image-wrap').classList.contains('enlarged')")


@pytest.mark.parametrize("viewport", SIZES)
def test_three_4_by_3_cameras_leave_the_size_fields_above_the_fold(page, serve, tmp_path, viewport):
    from latte.synthetic import make_scene

    sustech_cameras(tmp_path / "d", [make_scene(seed=5)], size=(640, 480))
    server = serve(tmp_path / "d")
    page.goto(server["url"] + "/")
    page.wait_for_function("window.latte && window.latte.viewer.count > 0 && window.latte.camera.image.complete",
                           timeout=30000)
    page.click("#propose")
    page.wait_for_function("window.latte.editor.boxes.length > 0", timeout=30000)
    page.evaluate("window.latte.editor.select(window.latte.editor.boxes[0].id)")
    page.wait_for_function("document.querySelectorAll('.camera-strip .thumb img').length === 2")
    _one_header_row(page)
    assert _bottom(page, "#boxform [name=h]") <= viewport["height"]
    page.screenshot(path=str(ARTIFACTS / f"layout_three_cameras_{viewport['width']}.png"))


@pytest.mark.parametrize("viewport", SIZES[:1])
def test_the_frames_heading_stays_over_a_long_object_table(page, server, viewport):
    store = server["app"].extensions["latte"].store
    boxes = [BoxAnnotation(f"b{k}", Box3D((5.0 + 2 * k, -20.0 + (k % 8) * 5, -0.9), (4.0, 1.8, 1.5), 0.0), "Car")
             for k in range(60)]
    store.save(SEQ, FRAME0, 0, boxes)
    _open(page, server)
    page.wait_for_function("document.querySelectorAll('#objects tbody tr').length === 60")
    page.evaluate("() => { const o = document.querySelector('#objects'); o.scrollTop = o.scrollHeight; }")
    assert page.evaluate("document.querySelector('#objects').scrollTop") > 200  # the table scrolled
    heading = page.evaluate("""() => { const r = document.querySelector('#frames h2').getBoundingClientRect();
        const hit = document.elementFromPoint(r.left + 10, r.top + r.height / 2);
        return {top: r.top, inside: document.querySelector('#frames').contains(hit)}; }""")
    assert heading["top"] >= 0 and heading["inside"]
    head = page.evaluate("""() => [document.querySelector('#objects thead th').getBoundingClientRect().top,
        document.querySelector('#objects').getBoundingClientRect().top]""")
    assert head[0] >= head[1] - 1  # the table's headings stay at the top of its scroll
    page.screenshot(path=str(ARTIFACTS / "layout_long_table.png"))
