"""A box's attributes in the page: occlusion and truncation (auto, with the computed values shown, or
the annotator's), the class's flags; one undo step each, saved, reloaded and exported to KITTI."""

from __future__ import annotations

import io
import urllib.request
import zipfile
from pathlib import Path

from pagehelpers import FRAME0, SEQ, _open, _open_with_a_box

from latte.labels.kitti import parse_label_line

ARTIFACTS = Path(__file__).resolve().parents[2] / "test-artifacts"


def _attributes(page):
    return page.evaluate("window.latte.editor.selected.attributes")


def test_occlusion_truncation_and_flags_are_set_undone_saved_and_exported(page, server, page_data):
    box = _open_with_a_box(page, server, page_data)
    page.evaluate("id => window.latte.editor.select(id)", box["id"])
    panel = page.locator("#box-attributes")
    panel.wait_for(state="visible")
    page.wait_for_function("document.querySelector('#box-attributes .computed').textContent.startsWith('auto:')")
    computed = page.locator("#box-attributes .computed").inner_text()
    assert "rays hidden" in computed and "truncated 0." in computed  # measured by the server, shown beside
    assert page.locator("#box-attributes .flags input").count() == 3  # Car's: parked, door open, emergency vehicle

    page.select_option("#box-attributes select.occluded", "2")
    page.wait_for_function("window.latte.editor.selected.attributes.occluded === 2")
    page.fill("#box-attributes input.truncated", "0.3")
    page.press("#box-attributes input.truncated", "Enter")
    page.wait_for_function("window.latte.editor.selected.attributes.truncated === 0.3")
    page.click("#box-attributes .flags input[data-flag=parked]")
    page.wait_for_function("(window.latte.editor.selected.attributes.flags || []).includes('parked')")
    page.locator("#viewer canvas").focus()
    page.keyboard.press("Control+z")  # the flag alone, one step
    page.wait_for_function("!(window.latte.editor.selected.attributes.flags || []).length")
    assert _attributes(page)["truncated"] == 0.3 and _attributes(page)["occluded"] == 2
    page.keyboard.press("Control+Shift+z")
    page.wait_for_function("(window.latte.editor.selected.attributes.flags || []).includes('parked')")
    page.fill("#box-attributes input.truncated", "7")
    page.press("#box-attributes input.truncated", "Enter")  # refused, said, nothing changed
    assert "from 0 to 1" in page.locator("#box-attributes .computed").inner_text()
    assert _attributes(page)["truncated"] == 0.3
    ARTIFACTS.mkdir(exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / "box_attributes.png"))
    page.locator("#viewer canvas").focus()
    page.keyboard.press("Control+s")
    page.wait_for_function("!window.latte.editor.dirty")

    _open(page, server)  # reloaded: the values came back from the store
    page.evaluate("id => window.latte.editor.select(id)", box["id"])
    page.wait_for_function("document.querySelector('#box-attributes select.occluded').value === '2'")
    assert page.locator("#box-attributes input.truncated").input_value() == "0.3"
    assert page.locator("#box-attributes .flags input[data-flag=parked]").is_checked()
    with urllib.request.urlopen(f"{server['url']}/api/sequences/{SEQ}/export?format=kitti") as response:
        files = zipfile.ZipFile(io.BytesIO(response.read()))
    [line] = files.read(f"label_2/{FRAME0}.txt").decode().splitlines()
    obj = parse_label_line(line)
    assert obj.occluded == 2 and obj.truncated == 0.3
    assert not [e for e in page.errors if "status of 422" not in e]
