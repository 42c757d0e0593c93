"""Boxes copied from one frame and pasted into another with Ctrl+C and Ctrl+V, one undo step."""

from __future__ import annotations

from pagehelpers import FRAME0, FRAME1, SEQ, _open

from latte.annotation import BoxAnnotation
from latte.geometry import Box3D

PARKED = Box3D((9.0, 4.0, -0.9), (4.5, 1.8, 1.5), 0.3)
OTHER = Box3D((20.0, -5.0, -0.9), (4.0, 1.7, 1.5), -0.2)


def _status(page, text, timeout=15000):
    page.wait_for_function(f"document.querySelector('#status').textContent.includes({text!r})", timeout=timeout)


def _boxes(page):
    return page.evaluate("window.latte.editor.boxes")


def test_a_box_copied_into_the_next_frame_keeps_its_track_and_is_unverified(page, server):
    store = server["app"].extensions["latte"].store
    store.save(SEQ, FRAME0, 0, [BoxAnnotation("parked", PARKED, "Car", track_id=7, verified=True, source="oneclick"),
                                BoxAnnotation("other", OTHER, "Van", track_id=8, verified=True)])
    store.save(SEQ, FRAME1, 0, [BoxAnnotation("o1", OTHER, "Van", track_id=8, source="tracked")])
    _open(page, server)
    page.locator("#viewer canvas").focus()
    page.evaluate("window.latte.editor.select('parked')")
    page.keyboard.press("Control+c")
    _status(page, "Copied box parked (Car)")
    page.keyboard.press("n")
    page.wait_for_function(f"window.latte.editor.frame === {FRAME1!r}")
    page.keyboard.press("Control+v")
    _status(page, "Pasted 1 box(es)")
    pasted = [b for b in _boxes(page) if b["id"] not in ("o1",)]
    [box] = pasted
    assert box["track_id"] == 7 and box["label"] == "Car" and box["verified"] is False and box["source"] == "manual"
    assert box["center"] == list(PARKED.center) and box["size"] == list(PARKED.size)
    assert page.evaluate("window.latte.editor.selectedId") == box["id"]
    page.keyboard.press("Control+z")  # one step
    page.wait_for_function("window.latte.editor.boxes.length === 1")

    page.evaluate("window.latte.editor.select(null)")
    page.keyboard.press("b")
    page.wait_for_function(f"window.latte.editor.frame === {FRAME0!r}")
    page.evaluate("window.latte.editor.select(null)")
    page.keyboard.press("Control+c")  # nothing selected: the whole frame
    _status(page, "Copied 2 boxes")
    page.keyboard.press("n")
    page.wait_for_function(f"window.latte.editor.frame === {FRAME1!r}")
    page.keyboard.press("Control+v")
    _status(page, "Pasted 2 box(es)")
    boxes = _boxes(page)
    assert len(boxes) == 3
    by_label = {b["label"]: b for b in boxes if b["id"] != "o1"}
    assert by_label["Car"]["track_id"] == 7
    assert by_label["Van"]["track_id"] is None  # track 8 has its box here already: the copy is another object
    page.keyboard.press("Control+z")
    page.wait_for_function("window.latte.editor.boxes.length === 1")
    page.keyboard.press("Control+Shift+z")
    page.wait_for_function("window.latte.editor.boxes.length === 3")
    page.keyboard.press("Control+s")
    _status(page, "Saved")
    saved = store.load(SEQ, FRAME1).boxes
    assert sorted(b.source for b in saved) == ["manual", "manual", "tracked"]
    page.keyboard.press("b")  # into the frame they came from: a metre aside, new objects
    page.wait_for_function(f"window.latte.editor.frame === {FRAME0!r}")
    page.keyboard.press("Control+v")
    _status(page, "Pasted 2 box(es)")
    car = [b for b in _boxes(page) if b["label"] == "Car" and b["id"] != "parked"][0]
    assert car["track_id"] is None and car["center"][:2] == [PARKED.center[0] + 1, PARKED.center[1] + 1]
    assert page.errors == []
