"""Sequence work in the page: interpolating a track between keyframes, frame sets not tracked."""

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
    track = page.evaluate("window.latte.editor.boxes[0].track_id")
    page.click("#frames .track-through")
    page.wait_for_function("document.querySelector('#status').textContent.includes('Tracked through')",
                           timeout=120000)
    assert "2 frame(s)" in page.inner_text("#status")
    store = AnnotationStore(server["annotations"])
    assert store.load(SEQ, FRAME0).revision == 1  # saved before tracking
    for frame in ("0000000001", "0000000002"):
        boxes = store.load(SEQ, frame).boxes
        assert [(b.track_id, b.source, b.verified) for b in boxes] == [(track, "tracked", False)], frame
