"""The page shows each class's size prior and where it comes from, and sets a class back to its default."""

from __future__ import annotations

from pagehelpers import FRAME0, SEQ, _open

from latte.annotation import BoxAnnotation
from latte.geometry import Box3D


def _status(page, text, timeout=15000):
    page.wait_for_function(f"document.querySelector('#status').textContent.includes({text!r})", timeout=timeout)


def test_the_sizes_dialog_shows_what_was_learned_and_sets_it_back(page, server):
    store = server["app"].extensions["latte"].store  # the server's own: it counts the saves it learns from
    cars = [BoxAnnotation(f"c{i}", Box3D((8.0 + 6 * i, 3.0, -0.9), (4.7, 1.9, 1.5), 0.0), "Car", verified=True)
            for i in range(6)]
    for k, frame in enumerate([FRAME0, "0000000001", "0000000002"]):
        store.save(SEQ, frame, 0, cars[2 * k: 2 * k + 2])
    _open(page, server)
    page.click("#objects .open-sizes")
    page.wait_for_selector("#sizes tr[data-class='Car']")
    row = page.locator("#sizes tr[data-class='Car']")
    assert "4.70 × 1.90 × 1.50" in row.inner_text() and "learned from 6 checked object(s)" in row.inner_text()
    van = page.locator("#sizes tr[data-class='Van']").inner_text()
    assert "5.10 × 1.90 × 2.20" in van and "0 of 5 checked objects" in van
    page.screenshot(path="test-artifacts/class-sizes.png")
    row.locator("button.reset").click()
    _status(page, "Car: the default size again")
    page.wait_for_function("document.querySelector(\"#sizes tr[data-class='Car']\").textContent.includes('3.90')")
    assert "set back by you" in row.inner_text()
    assert server["app"].extensions["latte"].learner.reset == {"Car"}
    row.locator("button.learn").click()
    _status(page, "Car: the size learned in this project")
    assert server["app"].extensions["latte"].learner.reset == set()
    page.keyboard.press("Escape")
    assert page.is_hidden("#sizes")
    assert page.errors == []
