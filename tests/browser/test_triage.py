"""The object table for triage: range and score columns, sorting, a range filter, unsure proposals
marked, and a selection of several rows deleted, relabelled and verified in one undo step each."""

from __future__ import annotations

from pagehelpers import FRAME0, SEQ, _open

from latte.annotation import BoxAnnotation
from latte.geometry import Box3D

RANGES = {"a": 8.0, "b": 15.0, "c": 30.0, "d": 45.0, "e": 55.0}
SCORES = {"a": 0.9, "b": 0.3, "c": 0.8, "d": 0.2, "e": 0.6}


def _listed(page):
    return page.evaluate("[...document.querySelectorAll('#objects tbody tr')].filter((r) => !r.hidden)"
                         ".map((r) => r.dataset.boxId)")


def _status(page, text, timeout=15000):
    page.wait_for_function(f"document.querySelector('#status').textContent.includes({text!r})", timeout=timeout)


def test_rows_sort_filter_and_a_selection_is_deleted_relabelled_and_verified_at_once(page, server):
    store = server["app"].extensions["latte"].store
    boxes = [BoxAnnotation(k, Box3D((r, 0.5 * r, -0.9), (4.0, 1.7, 1.5), 0.0), "Car", track_id=i, source="auto",
                           attributes={"score": SCORES[k], "proposal": "shape"})
             for i, (k, r) in enumerate(RANGES.items())]
    store.save(SEQ, FRAME0, 0, [boxes[i] for i in (2, 0, 4, 1, 3)])  # saved out of range order
    _open(page, server)
    row = page.locator("#objects tbody tr[data-box-id='b']")
    assert row.locator("td").nth(4).inner_text() == f"{RANGES['b'] * 5 ** 0.5 / 2:.1f}"
    assert row.locator("td").nth(5).inner_text() == ".30" and "unsure" in row.get_attribute("class")
    assert "unsure" not in (page.locator("#objects tbody tr[data-box-id='a']").get_attribute("class") or "")

    page.click("#objects thead th[data-sort=range]")
    assert _listed(page) == ["a", "b", "c", "d", "e"]
    page.click("#objects thead th[data-sort=range]")
    assert _listed(page) == ["e", "d", "c", "b", "a"]
    page.click("#objects thead th[data-sort=score]")
    assert _listed(page) == ["d", "b", "e", "c", "a"]
    page.click("#objects thead th[data-sort=score]")
    page.click("#objects thead th[data-sort=score]")  # a third click: the frame's own order
    assert _listed(page) == ["c", "a", "e", "b", "d"]

    page.fill("#objects .range-min", "30")  # the far ones (ranges 13, 34, 50, 61: c, d, e)
    assert _listed(page) == ["c", "e", "d"]
    assert "3 in range" in page.inner_text("#objects .count")
    page.click("#objects .marked-all")
    assert page.inner_text("#objects .marked-row .n") == "3 selected"
    page.click("#objects .marked-delete")
    page.wait_for_function("window.latte.editor.boxes.length === 2")
    page.keyboard.press("Control+z")  # one step brings all three back
    page.wait_for_function("window.latte.editor.boxes.length === 5")
    page.fill("#objects .range-min", "")
    assert len(_listed(page)) == 5

    page.click("#objects tbody tr[data-box-id='a'] td >> nth=0")  # a plain click: the one box shown
    page.click("#objects tbody tr[data-box-id='b'] td >> nth=0", modifiers=["Control"])
    assert page.inner_text("#objects .marked-row .n") == "2 selected"
    page.select_option("#objects .marked-label", "Van")
    page.wait_for_function("window.latte.editor.boxes.filter((b) => b.label === 'Van').length === 2")
    page.click("#objects .marked-verify")
    page.wait_for_function("window.latte.editor.boxes.filter((b) => b.verified).length === 2")
    page.keyboard.press("Control+z")
    page.wait_for_function("window.latte.editor.boxes.filter((b) => b.verified).length === 0")
    assert page.evaluate("window.latte.editor.boxes.filter((b) => b.label === 'Van').length") == 2

    page.click("#objects .marked-clear")
    page.click("#objects tbody tr[data-box-id='c'] td >> nth=0")
    page.click("#objects tbody tr[data-box-id='b'] td >> nth=0", modifiers=["Shift"])  # c, a, e, b
    assert page.inner_text("#objects .marked-row .n") == "4 selected"
    page.screenshot(path="test-artifacts/object-table-triage.png")
    page.locator("#viewer canvas").focus()
    page.keyboard.press("Delete")
    page.wait_for_function("window.latte.editor.boxes.length === 1")
    page.keyboard.press("Control+s")
    _status(page, "Saved")
    saved = store.load(SEQ, FRAME0)
    assert [b.id for b in saved.boxes] == ["d"]
    assert sorted(b.id for b in saved.deleted) == ["a", "b", "c", "e"]  # remembered: not proposed there again
    assert page.errors == []


def test_a_rectangle_in_the_top_view_selects_the_boxes_inside(page, server):
    store = server["app"].extensions["latte"].store
    boxes = [BoxAnnotation(k, Box3D((r, 0.5 * r, -0.9), (4.0, 1.7, 1.5), 0.0), "Car", track_id=i, source="auto",
                           attributes={"score": SCORES[k], "proposal": "shape"})
             for i, (k, r) in enumerate(RANGES.items())]
    store.save(SEQ, FRAME0, 0, boxes)
    _open(page, server)
    page.locator("#viewer canvas").focus()
    page.keyboard.press("Home")  # from straight above the sensor
    page.wait_for_timeout(200)
    at = {b.id: page.evaluate("p => window.latte.viewer.projectToScreen(p)", list(b.box.center)) for b in boxes}
    inside = ("b", "c")
    left, right = min(at[k]["x"] for k in inside) - 12, max(at[k]["x"] for k in inside) + 12
    top, bottom = min(at[k]["y"] for k in inside) - 12, max(at[k]["y"] for k in inside) + 12
    assert all(not (left <= at[k]["x"] <= right and top <= at[k]["y"] <= bottom) for k in at if k not in inside)
    page.keyboard.down("Alt")
    page.mouse.move(left, top)
    page.mouse.down()
    page.mouse.move((left + right) / 2, (top + bottom) / 2)
    page.mouse.move(right, bottom)
    page.mouse.up()
    page.keyboard.up("Alt")
    assert page.inner_text("#objects .marked-row .n") == "2 selected"
    marked = page.evaluate("[...document.querySelectorAll('#objects tbody tr.marked')].map((r) => r.dataset.boxId)")
    assert sorted(marked) == ["b", "c"]
    page.click("#objects .marked-verify")
    page.wait_for_function("window.latte.editor.boxes.filter((b) => b.verified).length === 2")
    assert page.errors == []
