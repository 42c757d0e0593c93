"""Sequence work in the page: interpolating a track between keyframes, tracking on, reviewing what is
left to check (U, Enter, the unverified filter, the overview)."""

from __future__ import annotations

from pagehelpers import FRAME0, SEQ, _open, _truth

from latte.annotation import BoxAnnotation
from latte.geometry import Box3D
from latte.store import AnnotationStore


def test_interpolate_track_fills_the_frame_between_keyframes(page, server, page_data):
    """Keyframes of one car in frames 0 and 2 (verified); select it, press I: frame 1 gets its box,
    saved and unverified, and the status says so."""
    store = AnnotationStore(server["annotations"])
    objects2, _, _ = _truth(page_data, "0000000002")
    objects0, ids, _ = _truth(page_data)
    car = max((o for o in objects0 if o["label"] == "Car"), key=lambda o: (ids == o["id"]).sum())
    for frame, objects in ((FRAME0, objects0), ("0000000002", objects2)):
        o = next(x for x in objects if x["id"] == car["id"])
        store.save(SEQ, frame, 0, [BoxAnnotation(f"key-{frame}", Box3D(o["center"], o["size"], o["yaw"]), "Car",
                                                 track_id=7, verified=True)])
    _open(page, server)
    page.click("#objects tbody tr td >> nth=0")
    page.wait_for_function("window.latte.editor.selectedId === 'key-0000000000'")
    page.keyboard.press("i")
    page.wait_for_function("document.querySelector('#status').textContent.includes('filled')", timeout=120000)
    assert "1 frame(s) filled" in page.inner_text("#status")
    between = store.load(SEQ, "0000000001").boxes
    assert [(b.track_id, b.source, b.verified) for b in between] == [(7, "interpolated", False)]
    truth1 = next(x for x in _truth(page_data, "0000000001")[0] if x["id"] == car["id"])
    assert sum((a - b) ** 2 for a, b in zip(between[0].box.center[:2], truth1["center"][:2], strict=True)) ** 0.5 < 0.3


def test_track_ten_on_saves_the_frames_it_reaches(page, server, page_data):
    """One-click a car in frame 0, then "track 10 on": the recording's two later frames get its track,
    saved and unverified, and the status says how many frames."""
    from pagehelpers import _best_car, _one_click

    _open(page, server)
    _, point = _best_car(page_data)
    _one_click(page, point)
    page.wait_for_function("window.latte.editor.boxes.length === 1")
    assert page.evaluate("window.latte.editor.boxes[0].track_id") is None  # offered: its track starts when saved
    page.click("#frames .track-through")
    page.wait_for_function("document.querySelector('#status').textContent.includes('Tracked through')",
                           timeout=120000)
    assert "2 frame(s)" in page.inner_text("#status")
    store = AnnotationStore(server["annotations"])
    assert store.load(SEQ, FRAME0).revision == 1  # saved before tracking
    track = store.load(SEQ, FRAME0).boxes[0].track_id
    assert track is not None and page.evaluate("window.latte.editor.boxes[0].track_id") == track  # the page has it
    for frame in ("0000000001", "0000000002"):
        boxes = store.load(SEQ, frame).boxes
        assert [(b.track_id, b.source, b.verified) for b in boxes] == [(track, "tracked", False)], frame


def _review_boxes(server, page_data):
    """Frame 0: two verified cars; frame 1: the first car tracked (unverified); frame 2: both cars,
    the second predicted.  Returns the truth objects used."""
    store = AnnotationStore(server["annotations"])
    objects0, ids, _ = _truth(page_data)
    cars = sorted((o for o in objects0 if o["label"] == "Car"), key=lambda o: -(ids == o["id"]).sum())[:2]

    def box(name, o, track, **kw):
        return BoxAnnotation(name, Box3D(o["center"], o["size"], o["yaw"]), "Car", track_id=track, **kw)

    store.save(SEQ, FRAME0, 0, [box("k0a", cars[0], 1, verified=True), box("k0b", cars[1], 2, verified=True)])
    store.save(SEQ, "0000000001", 0, [box("t1a", cars[0], 1, source="tracked")])
    store.save(SEQ, "0000000002", 0, [box("t2a", cars[0], 1, source="tracked"),
                                      box("t2b", cars[1], 2, source="tracked", attributes={"predicted": True})])
    return store


def test_u_walks_the_unverified_boxes_and_enter_accepts_them(page, server, page_data):
    store = _review_boxes(server, page_data)
    _open(page, server)
    page.keyboard.press("u")  # frame 0 is all verified: on to frame 1
    page.wait_for_function("window.latte.editor.frame === '0000000001' && window.latte.editor.selectedId === 't1a'")
    assert "Unverified" in page.inner_text("#status")
    page.keyboard.press("Enter")  # accepted, and on to frame 2's first
    page.wait_for_function("window.latte.editor.frame === '0000000002' && window.latte.editor.selectedId === 't2a'")
    assert [(b.id, b.verified) for b in store.load(SEQ, "0000000001").boxes] == [("t1a", True)]  # saved on leaving
    page.keyboard.press("u")  # the next in the same frame
    page.wait_for_function("window.latte.editor.selectedId === 't2b'")
    page.keyboard.press("Enter")
    page.keyboard.press("Enter")  # t2a is left: the search wraps round to this frame's first
    page.wait_for_function("window.latte.editor.boxes.every(b => b.verified)")
    page.keyboard.press("u")
    page.wait_for_function("document.querySelector('#status').textContent.includes('Every box of this recording')")
    page.keyboard.press("Control+z")  # each acceptance is an undoable step
    assert page.evaluate("window.latte.editor.boxes.filter(b => !b.verified).length") == 1
    assert page.errors == []


def test_the_object_table_can_list_only_unverified_boxes(page, server, page_data):
    _review_boxes(server, page_data)
    page.goto(server["url"] + "/?seq=" + SEQ + "&frame=0000000002")
    page.wait_for_function("window.latte && window.latte.editor.boxes.length === 2")
    page.evaluate("window.latte.editor.boxes[0].verified = true; window.latte.editor.markDirty()")
    page.check("#objects .only-unverified")
    rows = page.locator("#objects tbody tr")
    assert [r.is_visible() for r in rows.all()] == [False, True]
    assert page.inner_text("#objects .count") == "1 of 2 unverified"
    page.uncheck("#objects .only-unverified")
    assert all(r.is_visible() for r in rows.all()) and page.inner_text("#objects .count") == "2 objects"


def test_the_overview_shows_each_track_frame_by_frame_and_opens_a_cell(page, server, page_data):
    _review_boxes(server, page_data)
    _open(page, server)
    page.click("#frames .open-review")
    page.wait_for_selector("#review:not([hidden])")
    summary = page.inner_text("#review .summary")
    assert "2 track(s)" in summary and "2 verified" in summary and "3 to check in 2 frame(s)" in summary
    assert "1 missing" in summary  # track 2 has no box in frame 1
    data = page.evaluate("window.latte.review.data")
    assert [(t["track_id"], t["cells"]) for t in data["tracks"]] == [(1, "vmm"), (2, "v-p")]
    # the cells are drawn: a verified cell's green, a machine-made one's amber
    cell = page.evaluate("window.latte.review.cell")
    grid = page.locator("#review canvas.grid").bounding_box()

    def pixel(k, row):
        x, y = 120 + k * cell + cell / 2, 18 + row * 14 + 7
        return page.evaluate(f"""(() => {{ const c = document.querySelector('#review canvas.grid');
            const r = window.devicePixelRatio || 1;
            return Array.from(c.getContext('2d').getImageData({x} * r, {y} * r, 1, 1).data.slice(0, 3)); }})()""")

    assert pixel(0, 0) == [0x43, 0xA0, 0x47] and pixel(1, 0) == [0xF9, 0xA8, 0x25]
    assert pixel(2, 1) == [0xEF, 0x53, 0x50] and pixel(1, 1) == [0x5D, 0x2A, 0x2A]
    page.mouse.move(grid["x"] + 120 + 2 * cell + cell / 2, grid["y"] + 18 + 14 + 7)
    assert "track 2" in page.inner_text("#review .hover") and "predicted" in page.inner_text("#review .hover")
    page.mouse.click(grid["x"] + 120 + 2 * cell + cell / 2, grid["y"] + 18 + 14 + 7)
    page.wait_for_function("window.latte.editor.frame === '0000000002' && window.latte.editor.selectedId === 't2b'")
    assert page.locator("#review").is_hidden()
    assert page.errors == []


def test_f_flips_the_selected_box_and_its_tracks_unverified_boxes_after_this_frame(page, server, page_data):
    """Vehicles came facing backwards about half the time, with no flip key (6 actions through the yaw
    field).  F turns the selected box 180 degrees in one undo step and the track's unverified boxes of
    the later frames with it; a verified one there stays.  Shift+R shortens, R lengthens."""
    import math

    store = AnnotationStore(server["annotations"])
    objects0, ids, _ = _truth(page_data)
    car = max((o for o in objects0 if o["label"] == "Car"), key=lambda o: (ids == o["id"]).sum())
    box = Box3D(car["center"], car["size"], car["yaw"])
    store.save(SEQ, FRAME0, 0, [BoxAnnotation("k0", box, "Car", track_id=5, verified=True)])
    store.save(SEQ, "0000000001", 0, [BoxAnnotation("t1", box, "Car", track_id=5, source="tracked")])
    store.save(SEQ, "0000000002", 0, [BoxAnnotation("t2", box, "Car", track_id=5, source="tracked", verified=True)])
    _open(page, server)
    page.click("#objects tbody tr td >> nth=0")
    page.wait_for_function("window.latte.editor.selectedId === 'k0'")
    page.keyboard.press("f")
    page.wait_for_function("document.querySelector('#status').textContent.includes('flipped')", timeout=30000)
    [flipped] = page.evaluate("window.latte.editor.boxes")
    assert abs(math.remainder(flipped["yaw"] - car["yaw"] - math.pi, 2 * math.pi)) < 1e-9
    assert "1 later frame(s)" in page.inner_text("#status")
    later = store.load(SEQ, "0000000001").boxes[0]
    assert abs(math.remainder(later.box.yaw - car["yaw"] - math.pi, 2 * math.pi)) < 1e-9
    assert store.load(SEQ, "0000000002").boxes[0].box.yaw == car["yaw"]  # verified: the annotator's
    page.keyboard.press("Control+z")  # one undo step brings this frame's box back, and frame 1's
    page.wait_for_function(f"Math.abs(window.latte.editor.boxes[0].yaw - {car['yaw']}) < 1e-9")
    page.wait_for_function("document.querySelector('#status').textContent.includes('Undone')", timeout=30000)
    assert abs(math.remainder(store.load(SEQ, "0000000001").boxes[0].box.yaw - car["yaw"], 2 * math.pi)) < 1e-9
    length = page.evaluate("window.latte.editor.boxes[0].size[0]")
    page.keyboard.press("Shift+R")
    assert abs(page.evaluate("window.latte.editor.boxes[0].size[0]") - (length - 0.05)) < 1e-9
    page.keyboard.press("r")
    assert abs(page.evaluate("window.latte.editor.boxes[0].size[0]") - length) < 1e-9
    page.click(".flip")  # the button does what F does
    page.wait_for_function(f"Math.abs(Math.cos(window.latte.editor.boxes[0].yaw - {car['yaw']}) + 1) < 1e-9")
    assert page.errors == []
