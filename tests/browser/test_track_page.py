"""A track edited as one in the page: its class in every frame, another track merged into it, a split
refused where there is nothing before, a box's track id typed in the object table; each one undo step."""

from __future__ import annotations

from pagehelpers import FRAME0, SEQ, _open, _truth

from latte.annotation import BoxAnnotation
from latte.geometry import Box3D
from latte.store import AnnotationStore


def _status(page, text, timeout=30000):
    page.wait_for_function(f"document.querySelector('#status').textContent.includes({text!r})", timeout=timeout)


def test_a_track_s_class_merge_and_id_are_edited_for_every_frame_in_one_step(page, server, page_data):
    store = AnnotationStore(server["annotations"])
    objects, _, _ = _truth(page_data)
    o = next(x for x in objects if x["label"] == "Car")
    box = Box3D(o["center"], o["size"], o["yaw"])
    store.save(SEQ, FRAME0, 0, [BoxAnnotation("k0", box, "Van", track_id=5, verified=True)])
    store.save(SEQ, "0000000001", 0, [BoxAnnotation("t1", box, "Van", track_id=5, source="tracked")])
    store.save(SEQ, "0000000002", 0, [BoxAnnotation("t2", box, "Van", track_id=11, source="tracked")])
    _open(page, server)
    assert page.is_hidden("#track-edit")  # nothing selected
    page.click("#objects tbody tr td >> nth=0")
    page.wait_for_function("window.latte.editor.selectedId === 'k0'")
    assert page.inner_text("#track-edit .track-id") == "5"

    page.select_option("#track-edit .track-class", "Car")  # the class of the whole track
    _status(page, "Track 5 is Car")
    assert "1 other frame(s)" in page.inner_text("#status")
    assert page.evaluate("window.latte.editor.boxes[0].label") == "Car"
    assert store.load(SEQ, "0000000001").boxes[0].label == "Car"
    assert store.load(SEQ, "0000000002").boxes[0].label == "Van"  # track 11: another track
    page.keyboard.press("Control+z")  # one step: here and in frame 1
    _status(page, "Undone in this frame and 1 other frame(s)")
    assert page.evaluate("window.latte.editor.boxes[0].label") == "Van"
    assert store.load(SEQ, "0000000001").boxes[0].label == "Van"
    page.keyboard.press("Control+Shift+z")
    _status(page, "Redone")
    assert store.load(SEQ, "0000000001").boxes[0].label == "Car"

    page.fill("#track-edit .merge-with", "11")  # frame 2's box is this car too: the tracker lost it
    page.press("#track-edit .merge-with", "Enter")
    _status(page, "Track 11 is part of track 5 now")
    assert store.load(SEQ, "0000000002").boxes[0].track_id == 5

    page.click("#track-edit .split")  # frame 0 is the track's first: nothing to split it from
    _status(page, "nothing to split")
    assert store.load(SEQ, "0000000001").boxes[0].track_id == 5

    track = page.locator("#objects tbody tr input.track").first
    track.fill("x7")
    track.press("Enter")
    _status(page, "A track id is a whole number")
    assert page.evaluate("window.latte.editor.boxes[0].track_id") == 5
    assert track.input_value() == "5"
    track.fill("12")
    track.press("Enter")
    page.wait_for_function("window.latte.editor.boxes[0].track_id === 12")
    page.keyboard.press("Control+z")
    page.wait_for_function("window.latte.editor.boxes[0].track_id === 5")
    # The refused split answered 422: the browser logs the response, nothing else went wrong.
    assert [e for e in page.errors if "status of 422" not in e] == []


def test_a_proposal_deleted_before_the_frame_was_saved_is_remembered(page, server):
    """Propose all, delete one proposal, N: the frame is saved without it and remembers it as deleted
    (the server proposes nothing at its place again); Delete then undo forgets it."""
    store = AnnotationStore(server["annotations"])
    _open(page, server)
    page.click("#propose")
    page.wait_for_function("window.latte.editor.boxes.length > 3", timeout=15000)
    first, second = page.evaluate("window.latte.editor.boxes.slice(0, 2).map((b) => b.id)")
    page.locator("#viewer canvas").focus()
    for box_id in (first, second):
        page.evaluate(f"window.latte.editor.select({box_id!r})")
        page.keyboard.press("Delete")
    page.keyboard.press("Control+z")  # the second one back: not deleted after all
    page.wait_for_function(f"window.latte.editor.boxes.some((b) => b.id === {second!r})")
    page.keyboard.press("Control+s")
    page.wait_for_function("document.querySelector('#status').textContent.includes('Saved')")
    saved = store.load(SEQ, FRAME0)
    assert [b.id for b in saved.deleted] == [first]
    assert second in {b.id for b in saved.boxes} and first not in {b.id for b in saved.boxes}
    assert page.errors == []
