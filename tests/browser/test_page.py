"""The annotation page in a real Chromium against a real server and synthetic truth."""

from __future__ import annotations

import io
import json
import re
from pathlib import Path

import numpy as np
import pytest
from pagehelpers import FRAME0, FRAME1, SEQ, _best_car, _boxes, _one_click, _open, _open_with_a_box, _truth
from PIL import Image

from latte.geometry import Box3D, bev_iou
from latte.store import AnnotationStore


def test_page_shows_points_and_draws_them(page, server, page_data):
    _open(page, server)
    _, _, points = _truth(page_data)
    assert page.locator("#pointcount").inner_text() == f"{len(points):,} points"
    shot = Image.open(io.BytesIO(page.locator("#viewer canvas").screenshot())).convert("RGB")
    pixels = np.asarray(shot).reshape(-1, 3).astype(int)
    background = np.array([0x11, 0x13, 0x18])
    assert (np.abs(pixels - background).sum(axis=1) > 40).mean() > 0.05  # points are drawn
    assert page.errors == []


def test_the_page_runs_from_its_modules_as_from_its_bundle(page, server, page_data):
    server["app"].config["PAGE_BUNDLE"] = False  # as after an edit of a module, before `make install`
    _open(page, server)
    assert page.locator("script[src='/static/js/main.js']").count() == 1
    _, point = _best_car(page_data)
    _one_click(page, point)
    page.wait_for_function("window.latte.editor.boxes.length === 1")
    assert page.errors == []


def test_a_click_gives_a_box_the_size_of_the_car(page, server, page_data):
    _open(page, server)
    car, point = _best_car(page_data)
    before = _one_click(page, point)
    page.wait_for_function(f"window.latte.editor.boxes.length > {before}", timeout=10000)
    [box] = _boxes(page)
    fitted = Box3D(box["center"], box["size"], box["yaw"])
    assert bev_iou(fitted, Box3D(car["center"], car["size"], car["yaw"])) > 0.7
    assert box["source"] == "fusion" and box["label"] == "Car"  # the camera mask proposed the class
    assert page.locator("#objects tbody tr").count() == 1
    assert page.locator("#objects tbody tr.selected").count() == 1


def test_a_click_on_nothing_says_so_and_adds_nothing(page, server):
    _open(page, server)
    _one_click(page, [0.0, 0.0, 30.0])
    page.wait_for_timeout(300)
    assert "No point under the cursor" in page.locator("#status").inner_text()
    assert _boxes(page) == []


def test_label_move_rotate_undo_redo_save_and_reload(page, server, page_data):
    _open_with_a_box(page, server, page_data)
    start = _boxes(page)[0]
    page.select_option("#objects tbody tr select.label", "Van")
    assert _boxes(page)[0]["label"] == "Van"
    page.locator("#viewer canvas").focus()
    page.keyboard.press("ArrowUp")  # +0.1 m in x
    page.keyboard.press("Shift+Q")  # +5 degrees
    moved = _boxes(page)[0]
    assert moved["center"][0] == pytest.approx(start["center"][0] + 0.1)
    assert np.angle(np.exp(1j * (moved["yaw"] - start["yaw"]))) == pytest.approx(np.radians(5), abs=1e-6)
    page.keyboard.press("Control+z")  # rotation
    page.keyboard.press("Control+z")  # move
    undone = _boxes(page)[0]
    assert undone["center"] == start["center"] and undone["yaw"] == pytest.approx(start["yaw"])
    assert undone["label"] == "Van"
    page.keyboard.press("Control+Shift+z")
    assert _boxes(page)[0]["center"][0] == pytest.approx(start["center"][0] + 0.1)
    assert page.locator("#dirty").is_visible()
    page.keyboard.press("Control+s")
    page.wait_for_function("!window.latte.editor.dirty")
    saved = AnnotationStore(server["annotations"]).load(SEQ, FRAME0)
    assert saved.revision == 1 and saved.boxes[0].label == "Van"
    assert saved.boxes[0].box.center[0] == pytest.approx(start["center"][0] + 0.1)
    page.reload()
    page.wait_for_function("window.latte && window.latte.editor.boxes.length === 1", timeout=30000)
    assert _boxes(page)[0]["label"] == "Van"
    assert page.locator("#objects tbody tr select.label").input_value() == "Van"


def test_a_handle_drag_is_one_undo_step(page, server, page_data):
    _open_with_a_box(page, server, page_data)
    start = _boxes(page)[0]
    handle = page.evaluate("""() => {
        const h = window.latte.viewer.boxes.handles.children.find(m => m.userData.handle === '+l');
        return window.latte.viewer.projectToScreen([h.position.x, h.position.y, h.position.z]);
    }""")
    far = page.evaluate("""(b) => {
        const c = Math.cos(b.yaw), s = Math.sin(b.yaw), d = b.size[0] / 2 + 1.0;
        return window.latte.viewer.projectToScreen([b.center[0] + c * d, b.center[1] + s * d, b.center[2]]);
    }""", start)
    page.mouse.move(handle["x"], handle["y"])
    page.mouse.down()
    for k in range(1, 11):
        page.mouse.move(handle["x"] + (far["x"] - handle["x"]) * k / 10,
                        handle["y"] + (far["y"] - handle["y"]) * k / 10)
    page.mouse.up()
    dragged = _boxes(page)[0]
    assert dragged["size"][0] == pytest.approx(start["size"][0] + 1.0, abs=0.15)
    assert dragged["size"][1:] == start["size"][1:]
    page.keyboard.press("Control+z")
    assert _boxes(page)[0]["size"] == start["size"]


def test_stale_save_shows_the_conflict_and_keeps_the_edits(page, server, page_data):
    _open_with_a_box(page, server, page_data)
    mine = _boxes(page)[0]
    # Someone else saves the frame meanwhile.
    response = page.request.put(f"{server['url']}/api/frames/{SEQ}/{FRAME0}/annotation",
                                data=json.dumps({"revision": 0, "boxes": []}),
                                headers={"Content-Type": "application/json"})
    assert response.status == 200
    page.keyboard.press("Control+s")
    page.wait_for_selector("#conflict:not([hidden])")
    assert "someone saved" in page.locator("#conflict").inner_text().lower()
    assert page.locator("#conflict .detail").inner_text().endswith("their changes.")  # its own sentence
    assert _boxes(page) == [mine]  # nothing lost
    assert AnnotationStore(server["annotations"]).load(SEQ, FRAME0).boxes == ()  # nothing overwritten
    page.click("#conflict button.overwrite")
    page.wait_for_function("!window.latte.editor.dirty")
    saved = AnnotationStore(server["annotations"]).load(SEQ, FRAME0)
    assert saved.revision == 2 and [b.id for b in saved.boxes] == [mine["id"]]


def test_next_frame_saves_the_current_one(page, server, page_data):
    _open_with_a_box(page, server, page_data)
    page.locator("#propose-new").uncheck()  # tracking alone: the other objects are not proposed
    page.keyboard.press("n")  # the keys still work after a click on a checkbox
    page.wait_for_function(f"window.latte.editor.frame === '{FRAME1}'")
    saved = AnnotationStore(server["annotations"]).load(SEQ, FRAME0)
    assert saved.revision >= 1 and len(saved.boxes) == 1
    assert page.locator("ol.frames li.saved").first.inner_text() == FRAME0
    # The new frame had no boxes: the car was tracked into it, unverified, with its track id.
    page.wait_for_function("window.latte.editor.boxes.length === 1")
    [tracked] = _boxes(page)
    assert tracked["source"] == "tracked" and tracked["verified"] is False
    assert tracked["track_id"] == AnnotationStore(server["annotations"]).load(SEQ, FRAME0).boxes[0].track_id
    assert page.locator("#objects tbody tr.unverified").count() == 1
    assert "Tracked from" in page.locator("#status").inner_text()
    page.keyboard.press("Control+z")  # the tracking is one undoable step
    assert _boxes(page) == []


def test_tracking_into_a_frame_proposes_the_objects_that_entered(page, server, page_data):
    box = _open_with_a_box(page, server, page_data)
    assert page.locator("#propose-new").is_checked()  # on unless the annotator turned it off
    page.locator("#viewer canvas").focus()
    page.keyboard.press("n")
    page.wait_for_function(f"window.latte.editor.frame === '{FRAME1}'")
    page.wait_for_function("window.latte.editor.boxes.length > 1")
    boxes = _boxes(page)
    [tracked] = [b for b in boxes if b["source"] == "tracked"]
    assert box["track_id"] is None  # one-clicked, unsaved: no track yet; N saved it, and it got one
    assert tracked["track_id"] == AnnotationStore(server["annotations"]).load(SEQ, FRAME0).boxes[0].track_id
    new = [b for b in boxes if b["attributes"].get("new")]
    assert len(new) == len(boxes) - 1 and all(b["source"] == "auto" and not b["verified"] for b in new)
    assert len({b["track_id"] for b in boxes}) == len(boxes)  # each a track of its own
    assert "new object(s) proposed" in page.locator("#status").inner_text()
    page.keyboard.press("Control+z")  # one undoable step, as tracking alone
    assert _boxes(page) == []
    page.reload()  # the choice is kept for the next visit
    page.wait_for_function("window.latte && window.latte.editor.frame")
    page.locator("#propose-new").uncheck()
    page.reload()
    page.wait_for_function("window.latte && window.latte.editor.frame")
    assert not page.locator("#propose-new").is_checked()


def test_question_mark_lists_the_shortcuts(page, server):
    _open(page, server)
    page.keyboard.press("?")
    help_box = page.locator("#help")
    assert help_box.is_visible()
    text = help_box.inner_text()
    for shortcut in ("a + click", "Ctrl+Z", "Delete", "N / B"):
        assert shortcut in text
    page.keyboard.press("Escape")
    assert not help_box.is_visible()


def test_fusion_panels_show_masks_and_the_object_crop(page, server, page_data):
    _open(page, server)
    page.click("button.show-crop")
    assert "Select a box first" in page.locator(".crop").inner_text()
    page.click("button.show-masks")
    page.wait_for_selector(".masks img")
    assert "instance(s) from the masks file" in page.locator(".masks").inner_text()
    _open_with_a_box(page, server, page_data)
    page.click("button.show-crop")
    page.wait_for_selector(".crop img")
    assert page.locator(".crop img").get_attribute("src").startswith("data:image/jpeg")
    assert "Camera: Car, from the masks file" in page.locator(".camera-label").inner_text()


def test_the_cameras_class_is_one_click_away(page, server, page_data):
    box = _open_with_a_box(page, server, page_data)
    page.evaluate(f"window.latte.editor.replaceBox({{...window.latte.editor.box('{box['id']}'), label: null}})")
    page.click("button.show-crop")
    page.wait_for_selector("button.use-camera-label")
    page.click("button.use-camera-label")
    assert _boxes(page)[0]["label"] == "Car"
    page.keyboard.press("Control+z")  # one undoable step
    assert _boxes(page)[0]["label"] is None
    page.select_option("select.mask-source", "maskrcnn")  # no weights on the test server: said in words
    page.click("button.show-masks")
    page.wait_for_function("document.querySelector('.masks').textContent.includes('No Mask R-CNN weights')")
    assert "--maskrcnn-weights" in page.locator(".masks .notice").inner_text()
    assert [e for e in page.errors if "status of 503" not in e] == []  # the browser logs the 503 itself


def test_delete_key_removes_the_box_and_undo_brings_it_back(page, server, page_data):
    _open_with_a_box(page, server, page_data)
    page.locator("#viewer canvas").focus()
    page.keyboard.press("Delete")
    assert _boxes(page) == [] and page.locator("#objects tbody tr").count() == 0
    page.keyboard.press("Control+z")
    assert len(_boxes(page)) == 1 and page.locator("#objects tbody tr").count() == 1


def test_ground_points_can_be_hidden(page, server):
    _open(page, server)
    drawn = page.evaluate("window.latte.viewer.cloud.geometry.index")
    assert drawn is None  # every point drawn
    page.uncheck("#show-ground")
    visible = page.evaluate("window.latte.viewer.cloud.geometry.index.count")
    ground = page.evaluate("window.latte.editor.ground.reduce((a, g) => a + g, 0)")
    assert visible == page.evaluate("window.latte.viewer.count") - ground


def test_side_views_edit_a_face_precisely(page, server, page_data):
    _open_with_a_box(page, server, page_data)
    start = _boxes(page)[0]
    canvas = page.locator("#sideviews canvas")
    rect = canvas.bounding_box()
    # The top view is the left third; its vertical runs along the box length.
    per_pixel = page.evaluate("(() => { const c = window.latte.sideViews.cameras[0]; return (c.top - c.bottom); })()")
    per_pixel /= rect["height"]
    x = rect["x"] + rect["width"] / 6
    front_edge_y = rect["y"] + rect["height"] / 2 - (start["size"][0] / 2) / per_pixel
    page.mouse.move(x, front_edge_y)
    page.mouse.down()
    for k in range(1, 6):
        page.mouse.move(x, front_edge_y - k * (0.1 / per_pixel))  # 0.5 m further forward in 5 moves
    page.mouse.up()
    edited = _boxes(page)[0]
    assert edited["size"][0] == pytest.approx(start["size"][0] + 0.5, abs=0.05)
    assert edited["size"][1:] == start["size"][1:]
    page.keyboard.press("Control+z")  # the whole drag is one step
    assert _boxes(page)[0]["size"] == start["size"]


def test_points_can_be_coloured_by_camera_instance(page, server):
    _open(page, server)
    page.select_option("#colour", "instance")
    page.wait_for_function("window.latte.viewer.colourMode === 'instance'")
    ids = page.evaluate("Array.from(window.latte.viewer.instances)")
    assert max(ids) >= 1 and ids.count(-1) < len(ids)
    colours = np.asarray(page.evaluate("Array.from(window.latte.viewer.cloud.geometry.attributes.color.array)"))
    colours = colours.reshape(-1, 3)
    ground = np.asarray(page.evaluate("Array.from(window.latte.editor.ground)"), dtype=bool)
    ids = np.asarray(ids)
    import colorsys

    for k in sorted(set(ids[(ids >= 0) & ~ground].tolist()))[:5]:  # each instance in its own hue
        expected = colorsys.hls_to_rgb(((k * 137.508) % 360) / 360, 0.55, 0.85)
        assert np.allclose(colours[(ids == k) & ~ground], expected, atol=0.01), k
    assert np.allclose(colours[(ids == -1) & ~ground], 0.35)  # points of no instance in grey
    shot = Image.open(io.BytesIO(page.locator("#viewer canvas").screenshot())).convert("RGB")
    k = int(np.bincount(ids[(ids >= 0) & ~ground]).argmax())
    linear = np.array(colorsys.hls_to_rgb(((k * 137.508) % 360) / 360, 0.55, 0.85))
    rgb = np.where(linear <= 0.0031308, 12.92 * linear, 1.055 * linear ** (1 / 2.4) - 0.055) * 255  # sRGB output
    drawn = np.abs(np.asarray(shot).reshape(-1, 3).astype(float) - rgb).sum(axis=1) < 30
    assert drawn.sum() > 50  # the biggest instance's colour is on the screen


def test_every_shortcut_in_the_help_is_bound_to_an_action(page, server):
    _open(page, server)
    names = page.evaluate("""async () => {
        const { SHORTCUTS } = await import('/static/js/keymap.js');
        return SHORTCUTS.flatMap(row => Object.values(row.keys));
    }""")
    js = Path(__file__).resolve().parents[2] / "app" / "static" / "js"
    # The page's actions (main.js) and the box edits (Keyboard.js), each named as a key of its table
    source = (js / "main.js").read_text() + (js / "Keyboard.js").read_text()
    missing = sorted({n for n in names if re.search(rf"^\s+{n}(: |,$)", source, re.M) is None})
    assert names and missing == []
    page.keyboard.press("?")
    rows = page.locator("#help dt").all_inner_texts()
    assert "V" in rows and "D" in rows and "Q / E" in rows
