"""Team use in the page: the annotator's name is asked once and kept; the history says who saved
each revision; an old revision comes back as a new one."""

from __future__ import annotations

import pytest
from pagehelpers import FRAME0, SEQ, _open, _open_with_a_box

from latte.store import AnnotationStore


def test_saves_are_named_and_an_old_revision_can_be_restored(page, server, page_data):
    _open(page, server)
    assert "missing" in page.get_attribute("#annotator", "class")  # asked for until given
    page.fill("#annotator", "ana")
    page.press("#annotator", "Enter")  # a change commits it, and the keys are the page's again
    page.keyboard.press("o")
    page.wait_for_function("window.latte.editor.boxes.length > 0")  # propose all ran, not an 'o' in the name
    assert page.input_value("#annotator") == "ana"
    page.keyboard.press("Control+z")
    _open_with_a_box(page, server, page_data)
    page.keyboard.press("Control+s")
    page.wait_for_function("window.latte.editor.revision === 1")
    assert page.evaluate("window.latte.editor.selectedId")  # the new box is selected
    page.keyboard.press("Delete")
    page.keyboard.press("Control+s")
    page.wait_for_function("window.latte.editor.revision === 2")
    store = AnnotationStore(server["annotations"])
    assert [(r["user"], r["boxes"]) for r in store.revision_list(SEQ, FRAME0)] == [("ana", 1), ("ana", 0)]
    page.reload()  # the name is kept in the browser
    page.wait_for_function("window.latte && window.latte.editor.frame")
    assert page.input_value("#annotator") == "ana"
    page.click("#frames .open-history")
    page.wait_for_selector("#history:not([hidden])")
    rows = page.locator("#history tbody tr")
    assert rows.count() == 2 and "ana" in rows.nth(1).inner_text()
    rows.nth(1).locator("button.restore").click()  # revision 1, the one with the car
    page.wait_for_function("window.latte.editor.revision === 3 && window.latte.editor.boxes.length === 1")
    assert page.locator("#history").is_hidden() and "restored as revision 3" in page.inner_text("#status")
    assert [r["revision"] for r in store.revision_list(SEQ, FRAME0)] == [1, 2, 3]
    assert page.errors == []


def test_two_annotators_in_two_browsers_save_the_same_frame(browser, server, page_data):
    """Both open frame 0 and add a box; Ana saves first and wins; Ben's save finds her revision, sees the
    dialog and keeps his edits; choosing to load hers shows her box."""
    from pagehelpers import _best_car, _one_click

    pages = []
    for name in ("ana", "ben"):
        context = browser.new_context(viewport={"width": 1600, "height": 900}, bypass_csp=True)
        page = context.new_page()
        page.add_init_script(f"localStorage.setItem('latte.user', '{name}')")
        _open(page, server)
        pages.append(page)
    ana, ben = pages
    _, point = _best_car(page_data)
    for page in pages:
        _one_click(page, point)
        page.wait_for_function("window.latte.editor.boxes.length === 1")
    ana.keyboard.press("Control+s")
    ana.wait_for_function("window.latte.editor.revision === 1 && !window.latte.editor.dirty")
    bens_box = ben.evaluate("window.latte.editor.boxes[0].id")
    ben.keyboard.press("Control+s")
    ben.wait_for_selector("#conflict:not([hidden])")
    assert ben.evaluate("window.latte.editor.dirty") and ben.evaluate("window.latte.editor.boxes[0].id") == bens_box
    store = AnnotationStore(server["annotations"])
    assert [(r["revision"], r["user"]) for r in store.revision_list(SEQ, FRAME0)] == [(1, "ana")]
    ben.click("#conflict button.reload")
    ben.wait_for_function("window.latte.editor.revision === 1 && !window.latte.editor.dirty")
    assert ben.evaluate("window.latte.editor.boxes[0].id") == store.load(SEQ, FRAME0).boxes[0].id != bens_box
    for page in pages:
        page.context.close()


@pytest.mark.ask_name
def test_the_name_is_asked_once_before_the_first_save(page, server, page_data):
    """The README said the page asks for the name once; it did not ("user": null until typed)."""
    _open_with_a_box(page, server, page_data)
    page.keyboard.press("Control+s")
    page.wait_for_selector("#ask-name:not([hidden])")
    page.fill("#ask-name input", "-bad")
    page.press("#ask-name input", "Enter")
    assert "1-64 letters" in page.inner_text("#ask-name .why") and page.evaluate("window.latte.editor.dirty")
    page.fill("#ask-name input", "cleo")
    page.press("#ask-name input", "Enter")
    page.wait_for_function("window.latte.editor.revision === 1")
    assert page.locator("#ask-name").is_hidden() and page.input_value("#annotator") == "cleo"
    store = AnnotationStore(server["annotations"])
    assert [r["user"] for r in store.revision_list(SEQ, FRAME0)] == ["cleo"]
    page.keyboard.press("Delete")
    page.keyboard.press("Control+s")  # asked once: the next save goes straight through
    page.wait_for_function("window.latte.editor.revision === 2")
    page.fill("#annotator", "")  # cleared on purpose: saves go unnamed, and it is not asked again
    page.press("#annotator", "Enter")
    page.reload()
    page.wait_for_function("window.latte && window.latte.editor.frame")
    page.keyboard.press("o")
    page.wait_for_function("window.latte.editor.boxes.length > 0")
    page.keyboard.press("Control+s")
    page.wait_for_function("window.latte.editor.revision === 3")
    assert page.locator("#ask-name").is_hidden()
    assert [r["user"] for r in store.revision_list(SEQ, FRAME0)] == ["cleo", "cleo", None]
    assert page.errors == []
