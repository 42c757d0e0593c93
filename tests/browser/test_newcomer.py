"""The page as a newcomer meets it: the README's demo, drawing boxes by hand, the object table, the
camera panel's messages, and the everyday friction.  Every action goes through the mouse or keys."""

from __future__ import annotations

import io
import json
import os
import shutil
import signal
import socket
import subprocess
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from pagehelpers import FRAME0, FRAME1, SEQ, _best_car, _boxes, _one_click, _open, _open_with_a_box, _truth
from PIL import Image

from latte.annotation import BoxAnnotation
from latte.geometry import Box3D
from latte.oneclick import SIZE_PRIORS
from latte.store import AnnotationStore
from latte.synthetic import make_sequence, write_raw_sequence

REPO = Path(__file__).resolve().parents[2]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture()
def readme_demo(request):
    """`make demo` exactly as the README runs it, from the repository root (relative paths), on a free port."""
    port = _free_port()
    log_path = REPO / "test-artifacts" / "make-demo.log"  # kept when the test fails
    log_path.parent.mkdir(exist_ok=True)
    log = open(log_path, "w")  # noqa: SIM115  kept open for the server's life
    proc = subprocess.Popen(["make", "--no-print-directory", "demo", f"PORT={port}"], cwd=REPO, stdout=log,
                            stderr=subprocess.STDOUT, start_new_session=True)
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 180  # the first run writes the demo data
        while True:
            try:
                urllib.request.urlopen(f"{url}/api/sequences", timeout=2).close()
                break
            except OSError:
                if proc.poll() is not None or time.monotonic() > deadline:
                    log.close()
                    pytest.fail("make demo did not serve: " + log_path.read_text()[-2000:])
                time.sleep(0.3)
        yield url
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=20)
        log.close()
        if getattr(request.node, "rep_call", None) is not None and request.node.rep_call.passed:
            log_path.unlink()


def _overlay_pixels(page) -> int:
    """Pixels the camera overlay has drawn (boxes projected on the image)."""
    return page.evaluate("""(() => {
        const c = document.querySelector('#camera canvas.overlay');
        if (!c.width) return 0;
        const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
        let n = 0;
        for (let i = 3; i < d.length; i += 4) if (d[i] > 0) n += 1;
        return n;
    })()""")


def test_the_readme_demo_shows_the_camera_image_with_boxes_on_it(page, readme_demo):
    page.goto(readme_demo + "/")
    page.wait_for_function("window.latte && window.latte.timings.firstRender", timeout=30000)
    page.wait_for_function("document.querySelector('img.camera').naturalWidth > 0", timeout=10000)
    assert "no camera image" not in page.locator("#camera").inner_text()
    seq = page.evaluate("window.latte.editor.seq")
    truth = REPO / "demo_data" / "2000_01_01" / seq / "truth"
    objects = json.loads((truth / f"{FRAME0}.json").read_text())["objects"]
    ids = np.load(truth / f"{FRAME0}_point_ids.npy")
    points = page.evaluate("Array.from(window.latte.editor.points)")
    points = np.asarray(points, dtype=np.float32).reshape(-1, 4)
    car = max((o for o in objects if o["label"] == "Car"), key=lambda o: np.count_nonzero(ids == o["id"]))
    mine = points[ids == car["id"], :3]
    click = mine[np.argmax(mine[:, 2])]
    before = _overlay_pixels(page)
    _one_click(page, click)
    page.wait_for_function("window.latte.editor.boxes.length > 0", timeout=10000)
    page.wait_for_timeout(200)
    assert _overlay_pixels(page) > before + 200  # the box is drawn on the camera image


def _controls(page):
    return page.evaluate("""() => [...document.querySelectorAll('button, select, input')]
        .filter(el => el.offsetParent !== null && !el.closest('#help, #conflict'))
        .map(el => {
            const r = el.getBoundingClientRect();
            const hit = document.elementFromPoint(r.left + r.width / 2, r.top + r.height / 2);
            const inside = r.left >= 0 && r.right <= window.innerWidth && r.top >= 0;
            return {name: el.id || el.className || el.name || el.tagName,
                    covered: !inside || !(hit === el || el.contains(hit)),
                    by: hit ? (hit.className || hit.tagName) : null};
        })""")


@pytest.mark.parametrize("viewport", [{"width": 1280, "height": 720}, {"width": 1600, "height": 900}])
def test_after_an_image_error_no_control_is_covered_and_every_button_clicks(page, server):
    page.route("**/image", lambda route: route.fulfill(status=500, body="gone"))
    _open(page, server)
    page.wait_for_function("document.querySelector('.camera-message').textContent.includes('no camera image')")
    page.click("#propose")  # a frame with unsaved boxes: the header says "unsaved" too
    page.wait_for_function("window.latte.editor.dirty && window.latte.editor.boxes.length > 0")
    covered = [c for c in _controls(page) if c["covered"]]
    assert covered == []
    for selector in ("#undo", "#redo", "#save", "#track", "#draw", "#draw", "button.show-masks",
                     "button.show-crop", "#objects .accept-all", "#help-button", "#help"):
        page.click(selector, timeout=3000)  # Playwright refuses a click another element would take
    assert page.locator(".masks img").count() == 1  # the masks button did its work
    assert "Select a box first" in page.locator(".crop").inner_text()


def _drag(page, a, b, steps=8):
    page.mouse.move(*a)
    page.mouse.down()
    for k in range(1, steps + 1):
        page.mouse.move(a[0] + (b[0] - a[0]) * k / steps, a[1] + (b[1] - a[1]) * k / steps)
    page.mouse.up()


def _screen(page, xyz):
    p = page.evaluate("p => window.latte.viewer.projectToScreen(p)", [float(v) for v in xyz])
    return p["x"], p["y"]


def test_draw_a_box_on_the_ground_in_the_3d_view(page, server):
    _open(page, server)
    z = page.evaluate("window.latte.viewer.groundLevel()")
    page.keyboard.press("d")
    assert page.locator("#draw").get_attribute("aria-pressed") == "true"
    page.select_option("#draw-class", "Truck")
    # Corners 8 m apart along the view's up direction (+x here) and 3 m across.
    up = page.evaluate("window.latte.viewer.screenUpOnGround().toArray()")
    assert up[0] > 0.99
    _drag(page, _screen(page, (14.0, 4.0, z)), _screen(page, (22.0, 1.0, z)))
    page.wait_for_function("window.latte.editor.boxes.length === 1")
    [box] = _boxes(page)
    assert box["label"] == "Truck" and box["source"] == "manual"
    assert box["size"][0] == pytest.approx(8.0, abs=0.25) and box["size"][1] == pytest.approx(3.0, abs=0.25)
    assert box["size"][2] == pytest.approx(SIZE_PRIORS["Truck"][2])
    assert box["center"][:2] == pytest.approx([18.0, 2.5], abs=0.25) and abs(np.sin(box["yaw"])) < 0.05
    index = server["app"].extensions["latte"].frames.get(
        server["app"].extensions["latte"].dataset.frame(SEQ, FRAME0)).frame.index
    bottom = box["center"][2] - box["size"][2] / 2
    assert bottom == pytest.approx(index.ground_under(np.array(box["center"][:2])), abs=1e-6)  # the road there
    assert page.locator("#draw").get_attribute("aria-pressed") == "false"
    page.keyboard.press("Control+z")  # one undoable step
    assert _boxes(page) == []
    page.click("#draw")  # the toolbar button does the same; a click places the class's usual footprint
    page.select_option("#draw-class", "Pedestrian")
    page.mouse.click(*_screen(page, (10.0, -2.0, z)))
    page.wait_for_function("window.latte.editor.boxes.length === 1")
    assert _boxes(page)[0]["size"] == pytest.approx(list(SIZE_PRIORS["Pedestrian"]))


def test_draw_a_box_in_the_top_side_view(page, server, page_data):
    first = _open_with_a_box(page, server, page_data)
    page.keyboard.press("d")
    canvas = page.locator("#sideviews canvas").bounding_box()
    span = page.evaluate("(() => { const c = window.latte.sideViews.cameras[0]; return c.top - c.bottom; })()")
    per_pixel = span / canvas["height"]
    cx, cy = canvas["x"] + canvas["width"] / 6, canvas["y"] + canvas["height"] / 2
    # In the top view the box's heading points up: drag 2 m along it and 1 m across, beside the box.
    start = (cx + (first["size"][1] / 2 + 0.3) / per_pixel, cy + 1.0 / per_pixel)
    _drag(page, start, (start[0] + 1.0 / per_pixel, start[1] - 2.0 / per_pixel))
    page.wait_for_function("window.latte.editor.boxes.length === 2")
    drawn = _boxes(page)[1]
    assert drawn["size"][:2] == pytest.approx([2.0, 1.0], abs=0.1)
    assert np.cos(drawn["yaw"] - first["yaw"]) > 0.999  # aligned with the box it was drawn beside


def test_a_refused_click_offers_to_place_a_box(page, server, page_data):
    _open(page, server)
    objects, ids, points = _truth(page_data)
    ground = np.asarray(page.evaluate("Array.from(window.latte.editor.ground)"), dtype=bool)
    wall = next(o for o in objects if o["label"] == "Wall" and o["size"][0] > 25)
    mine = np.flatnonzero((ids == wall["id"]) & ~ground)
    _one_click(page, points[mine[len(mine) // 2], :3])
    offer = page.locator("#status button.action")
    offer.wait_for(state="visible", timeout=10000)
    assert "spans more than" in page.locator("#status").inner_text()
    assert offer.inner_text() == "a truck against it? place a Truck box"  # the refusal said wall or building
    offer.click()
    [box] = _boxes(page)
    assert box["label"] == "Truck" and box["size"] == list(SIZE_PRIORS["Truck"])
    page.keyboard.press("Control+z")
    assert _boxes(page) == []


@pytest.fixture(scope="module")
def bare_data(tmp_path_factory) -> Path:
    """A recording without instance masks (and the test server has no weights)."""
    root = tmp_path_factory.mktemp("bare")
    drive = write_raw_sequence(make_sequence(seed=1, n_frames=2), root, date="2000_01_01", drive=1)
    shutil.rmtree(drive / "instances")
    return root


def test_without_masks_the_camera_panel_says_so_in_one_line(page, serve, bare_data):
    server = serve(bare_data)
    _open(page, server)
    page.click("button.show-masks")
    notice = page.locator(".masks .notice")
    notice.wait_for(timeout=10000)
    assert notice.inner_text().startswith("No camera masks for this frame") and len(notice.inner_text()) < 120
    assert not page.locator(".masks details").evaluate("d => d.open")  # the whole reason is one click away
    assert "latte weights download --maskrcnn" in page.locator(".masks details").text_content()
    side = page.locator("#sideviews").bounding_box()
    assert side["y"] + side["height"] < 900  # the side views stay in view


def test_without_masks_a_box_is_labelled_by_its_size(page, serve, bare_data):
    server = serve(bare_data)
    _open(page, server)
    _, point = _best_car(bare_data)
    _one_click(page, point)
    page.wait_for_function("window.latte.editor.boxes.length === 1")
    [box] = _boxes(page)
    assert box["label"] == "Car" and box["attributes"] == {"proposal": "size"} and not box["verified"]
    assert page.locator("#objects tbody select.label").input_value() == "Car"
    assert "from its size" in page.locator("#status").inner_text()


@pytest.mark.parametrize("viewport", [{"width": 1280, "height": 720}])
def test_the_object_table_fits_and_verifying_is_one_key(page, server, page_data):
    _open_with_a_box(page, server, page_data)
    objects, ids, points = _truth(page_data)
    cars = sorted((o for o in objects if o["label"] == "Car"), key=lambda o: -np.count_nonzero(ids == o["id"]))
    mine = points[ids == cars[1]["id"], :3]
    _one_click(page, mine[np.argmax(mine[:, 2])])
    page.wait_for_function("window.latte.editor.boxes.length === 2")
    section = page.locator("#objects").bounding_box()
    for checkbox in page.locator("#objects input.verified").all():
        r = checkbox.bounding_box()
        assert checkbox.is_visible() and section["x"] <= r["x"] <= section["x"] + section["width"] - r["width"]
    clipped = page.evaluate("""[...document.querySelectorAll('#objects th, #objects tbody td')]
        .filter(td => !td.querySelector('select, input') && td.scrollWidth > td.clientWidth + 1)
        .map(td => td.textContent)""")
    assert clipped == []
    page.locator("#objects tbody tr").nth(1).locator("td").first.click()  # select the second box
    page.keyboard.press("v")
    assert [b["verified"] for b in _boxes(page)] == [False, True]
    assert page.locator("#objects input.verified").nth(1).is_checked()
    page.click("#objects .accept-all")
    assert [b["verified"] for b in _boxes(page)] == [True, True]
    page.keyboard.press("Control+z")  # accept all is one step
    assert [b["verified"] for b in _boxes(page)] == [False, True]


def test_an_empty_frame_shows_the_hint_until_the_first_box(page, server, page_data):
    _open(page, server)
    hint = page.locator("#viewer .canvas-hint")
    assert hint.is_visible() and "Hold A and click" in hint.inner_text()
    _, point = _best_car(page_data)
    _one_click(page, point)
    page.wait_for_function("window.latte.editor.boxes.length === 1")
    assert not hint.is_visible()


def test_the_start_view_frames_the_road_ahead_and_z_looks_from_the_sensor(page, server, page_data):
    _open(page, server)
    rect = page.locator("#viewer canvas").bounding_box()
    for x in (5.0, 20.0, 40.0):
        sx, sy = _screen(page, (x, 0.0, -1.7))
        assert rect["x"] < sx < rect["x"] + rect["width"] and rect["y"] < sy < rect["y"] + rect["height"], x
    near, far = _screen(page, (5.0, 0.0, -1.7)), _screen(page, (40.0, 0.0, -1.7))
    assert near[1] - far[1] > 0.5 * rect["height"]  # 5-40 m ahead take most of the view's height
    box = _open_with_a_box(page, server, page_data)
    page.evaluate("window.latte.editor.select(null)")
    page.locator("#objects tbody tr td").first.click()  # a row click frames its box
    camera = page.evaluate("window.latte.viewer.camera.position.toArray()")
    assert np.hypot(*camera[:2]) < np.hypot(*box["center"][:2])  # seen from the sensor's side


def test_numeric_fields_say_what_is_wrong_and_undo_acts_on_the_box(page, server, page_data):
    box = _open_with_a_box(page, server, page_data)
    width = page.locator("#boxform input[name=w]")
    width.fill("-1")
    width.press("Enter")
    assert "width must be a number above 0" in page.locator(".form-error").inner_text()
    assert _boxes(page)[0]["size"] == box["size"]
    height = page.locator("#boxform input[name=h]")
    height.fill("2.5")
    height.press("Enter")
    assert _boxes(page)[0]["size"][2] == 2.5 and page.locator(".form-error").inner_text() == ""
    height.fill("1.42")  # typed, not committed
    height.press("Control+z")
    assert _boxes(page)[0]["size"][2] == box["size"][2]  # the box's last edit was undone
    assert float(height.input_value()) == pytest.approx(box["size"][2], abs=0.005)
    height.press("Control+Shift+z")
    assert _boxes(page)[0]["size"][2] == 2.5
    height.blur()
    assert _boxes(page)[0]["size"][2] == 2.5  # blur after a redo commits nothing new


def _colour_pixels(image: Image.Image, rgb, tolerance=60) -> int:
    pixels = np.asarray(image.convert("RGB")).reshape(-1, 3).astype(int)
    return int((np.abs(pixels - np.array(rgb)).sum(axis=1) < tolerance).sum())


def test_tracked_and_predicted_boxes_stand_out(page, server, page_data):
    objects, _, _ = _truth(page_data, FRAME1)
    car, truck = (next(o for o in objects if o["label"] == k) for k in ("Car", "Truck"))
    boxes = [BoxAnnotation(id=k, box=Box3D(o["center"], o["size"], o["yaw"]), label=o["label"], track_id=i,
                           source="tracked", attributes={"predicted": k == "p"})
             for i, (k, o) in enumerate((("t", car), ("p", truck)))]
    AnnotationStore(server["annotations"]).save(SEQ, FRAME1, 0, boxes)
    page.goto(f"{server['url']}/?seq={SEQ}&frame={FRAME1}")
    page.wait_for_function("window.latte && window.latte.timings.firstRender", timeout=30000)
    page.wait_for_timeout(300)
    top = Image.open(io.BytesIO(page.locator("#viewer canvas").screenshot()))
    assert _colour_pixels(top, (0xFF, 0x3D, 0xF5)) > 250  # the predicted truck, hot magenta, filled
    assert _colour_pixels(top, (0x4F, 0xC3, 0xF7), 40) > 100  # the tracked car in its class colour
    assert page.locator("#objects tbody tr.predicted").count() == 1


def test_a_second_click_on_a_boxed_object_selects_its_box(page, server, page_data):
    first = _open_with_a_box(page, server, page_data)
    page.keyboard.press("Escape")
    _, point = _best_car(page_data)
    asked = []
    page.on("request", lambda r: asked.append(r.url) if r.url.endswith("/oneclick") else None)
    _one_click(page, point)
    page.wait_for_function("window.latte.editor.selectedId !== null")
    assert [b["id"] for b in _boxes(page)] == [first["id"]]
    assert page.evaluate("window.latte.editor.selectedId") == first["id"]
    assert "already has a box" in page.locator("#status").inner_text()
    assert asked == []  # the point lies in the box: answered on the page, no request


def test_reference_labels_show_and_import(page, serve, kitti_object):
    server = serve(kitti_object)
    page.goto(f"{server['url']}/?seq=object-training&frame=000001")
    page.wait_for_function("window.latte && window.latte.timings.firstRender", timeout=30000)
    page.wait_for_function("window.latte.editor.reference.length > 0")
    n = page.evaluate("window.latte.editor.reference.length")
    row = page.locator("#objects .reference-row")
    assert row.is_visible() and f"reference labels ({n})" in row.inner_text()
    assert page.evaluate("window.latte.viewer.reference.group.children.length") == n + 1  # + the handles group
    page.uncheck("#objects input.show-reference")
    assert page.evaluate("window.latte.viewer.reference.group.children.length") == 1
    page.click("#objects button.import-reference")
    assert len(_boxes(page)) == n and {b["source"] for b in _boxes(page)} == {"imported"}
    page.click("#objects button.import-reference")  # twice adds nothing twice
    assert len(_boxes(page)) == n
    page.keyboard.press("Control+z")
    assert _boxes(page) == []


@pytest.mark.parametrize("viewport", [{"width": 1280, "height": 720}])
def test_the_current_frame_stays_in_view_in_a_long_list(page, serve, kitti_data):
    server = serve(kitti_data / "kitti" / "raw")
    seq = server["app"].extensions["latte"].dataset.sequences
    [raw] = [s for s in seq.values() if s.layout == "kitti_raw"]
    last = raw.frames[-1].frame_id
    page.goto(f"{server['url']}/?seq={raw.id}&frame={last}")
    page.wait_for_function("window.latte && window.latte.timings.firstRender", timeout=60000)
    li = page.locator("ol.frames li.current")
    assert li.inner_text() == last
    box, view = li.bounding_box(), page.locator("ol.frames").bounding_box()
    assert view["y"] <= box["y"] and box["y"] + box["height"] <= view["y"] + view["height"] + 1
    assert box["y"] + box["height"] <= 720


def test_propose_all_adds_every_object_in_one_step(page, server, page_data):
    _open(page, server)
    page.click("#propose")
    page.wait_for_function("window.latte.editor.boxes.length > 3", timeout=15000)
    boxes = _boxes(page)
    assert {b["source"] for b in boxes} == {"auto"} and not any(b["verified"] for b in boxes)
    assert "proposed" in page.locator("#status").inner_text()
    objects, ids, _ = _truth(page_data)
    cars = [o for o in objects if o["label"] == "Car" and np.count_nonzero(ids == o["id"]) >= 30]
    for car in cars:  # every well-seen car has its proposal
        assert any(np.hypot(*np.subtract(b["center"][:2], car["center"][:2])) < 0.5 for b in boxes), car["id"]
    page.locator("#viewer canvas").focus()
    page.keyboard.press("o")  # again: everything overlaps what is there now
    page.wait_for_function("document.querySelector('#status').textContent.includes('0 box(es) proposed')")
    assert len(_boxes(page)) == len(boxes)
    page.keyboard.press("Control+z")  # the proposals were one step
    assert _boxes(page) == []


def test_enter_and_escape_in_a_field_and_a_picked_class_hand_the_keys_back(page, server, page_data):
    """After Enter in a numeric field, U, V, N did nothing until a click elsewhere; after picking a class
    in the table's menu, V turned the class to Van instead of verifying."""
    _open_with_a_box(page, server, page_data)
    page.fill("#boxform [name=l]", "4.25")
    page.press("#boxform [name=l]", "Enter")
    assert _boxes(page)[0]["size"][0] == 4.25
    page.keyboard.press("v")  # the page's V, not a "v" typed into the field
    assert _boxes(page)[0]["verified"] is True
    page.fill("#boxform [name=w]", "-1")  # a bad value keeps the field to be fixed
    page.press("#boxform [name=w]", "Enter")
    assert page.evaluate("document.activeElement.name") == "w"
    page.press("#boxform [name=w]", "Escape")  # drops the text and hands the keys back
    page.keyboard.press("v")
    assert _boxes(page)[0]["verified"] is False and _boxes(page)[0]["size"][1] > 0
    menu = page.locator("#objects tbody tr select.label").first
    menu.select_option("Truck")
    assert _boxes(page)[0]["label"] == "Truck"
    page.keyboard.press("v")
    assert _boxes(page)[0]["label"] == "Truck" and _boxes(page)[0]["verified"] is True
    menu.focus()  # focused again by hand: letters are still shortcuts, never a pick
    page.keyboard.press("v")
    assert _boxes(page)[0]["label"] == "Truck" and _boxes(page)[0]["verified"] is False
    assert page.evaluate("document.activeElement.tagName") != "SELECT"
    assert page.errors == []


def test_zoom_has_limits_home_looks_down_and_the_address_names_the_frame(page, server, page_data):
    _open(page, server)
    canvas = page.locator("#viewer canvas").bounding_box()
    page.mouse.move(canvas["x"] + canvas["width"] / 2, canvas["y"] + canvas["height"] / 2)
    for _ in range(60):
        page.mouse.wheel(0, -2000)  # in as far as it goes
    page.wait_for_timeout(200)
    near = page.evaluate("window.latte.viewer.camera.position.distanceTo(window.latte.viewer.controls.target)")
    for _ in range(80):
        page.mouse.wheel(0, 4000)  # and out
    page.wait_for_timeout(200)
    far = page.evaluate("window.latte.viewer.camera.position.distanceTo(window.latte.viewer.controls.target)")
    assert 0.99 <= near <= 1.5 and 400 <= far <= 600.01, (near, far)
    page.keyboard.press("Home")
    page.wait_for_timeout(100)
    sx, sy = _screen(page, (0.0, 0.0, 0.0))
    ahead = _screen(page, (20.0, 0.0, 0.0))
    assert canvas["x"] < sx < canvas["x"] + canvas["width"] and canvas["y"] < sy < canvas["y"] + canvas["height"]
    assert ahead[1] < sy - 50 and abs(ahead[0] - sx) < 5  # straight down, the road ahead up the screen
    assert f"seq={SEQ}" in page.url and f"frame={FRAME0}" in page.url
    page.keyboard.press("n")
    page.wait_for_function(f"location.search.includes('frame={FRAME1}')")
    page.reload()  # a reload comes back to that frame
    page.wait_for_function(f"window.latte && window.latte.editor.frame === '{FRAME1}'", timeout=30000)
    assert page.errors == []
