"""Every camera in the page: a SUSTechPOINTS scene's front, left and right images, the boxes projected
into each with their id and class, a click on a projected box selecting it, the image enlarged."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from camera_scenes import sustech_cameras  # noqa: E402

from latte.exchange import import_sequence  # noqa: E402
from latte.synthetic import make_scene  # noqa: E402

ARTIFACTS = Path(__file__).resolve().parents[2] / "test-artifacts"


@pytest.fixture(scope="module")
def camera_data(tmp_path_factory):
    root = tmp_path_factory.mktemp("cameras")
    sustech_cameras(root, [make_scene(seed=5), make_scene(seed=6)])
    return root


def _a_hit(page):
    """A box drawn on the large image, and a point of the image inside its projection: [id, x, y] on
    screen.  Where that point is in several boxes' projections the id is the nearest box's (the one a
    click there selects, as an annotator clicking a car in front of another means it)."""
    return page.evaluate("""() => {
      const cam = window.latte.camera, r = cam.overlay.getBoundingClientRect();
      const k = r.width / cam.image.naturalWidth, w = cam.image.naturalWidth, h = cam.image.naturalHeight;
      const inside = (o, x, y) => x >= o.rect[0] && x <= o.rect[2] && y >= o.rect[1] && y <= o.rect[3];
      const hit = cam.hits.find((o) => o.rect[2] > 10 && o.rect[0] < w - 10);
      const x = (Math.max(hit.rect[0], 0) + Math.min(hit.rect[2], w)) / 2;
      const y = (Math.max(hit.rect[1], 0) + Math.min(hit.rect[3], h)) / 2;
      const nearest = cam.hits.filter((o) => inside(o, x, y)).sort((a, b) => a.depth - b.depth)[0];
      return [nearest.id, r.left + x * k, r.top + y * k];
    }""")


def test_every_camera_shows_its_projected_boxes_and_a_click_selects_one(page, serve, camera_data):
    server = serve(camera_data)
    state = server["app"].extensions["latte"]
    import_sequence(state.dataset, state.store, "scene-cams", "sustechpoints")
    page.goto(server["url"] + "/?seq=scene-cams&frame=000000")
    page.wait_for_function("window.latte && window.latte.viewer.count > 0 && window.latte.camera.hits.length > 0",
                           timeout=30000)
    assert page.evaluate("[...document.querySelectorAll('#camera select.camera-pick option')].map(o => o.value)") == [
        "front", "left", "right"]
    assert page.evaluate("[...document.querySelectorAll('.camera-strip .thumb')].map(b => b.dataset.camera)") == [
        "left", "right"]
    front = set(page.evaluate("window.latte.camera.hits.map(h => h.id)"))
    box_id, x, y = _a_hit(page)
    page.mouse.click(x, y)  # the real mouse, on the projected box
    page.wait_for_function(f"window.latte.editor.selectedId === {box_id!r}")

    page.click(".camera-strip .thumb[data-camera=left]")
    page.wait_for_function("window.latte.camera.current === 'left' && window.latte.camera.image.complete")
    page.wait_for_function("window.latte.camera.hits.length > 0")
    assert "camera=left" in page.evaluate("window.latte.camera.image.src")
    left = set(page.evaluate("window.latte.camera.hits.map(h => h.id)"))
    assert left and not left & front  # the cameras look different ways: none of front's boxes is left's
    box_id, x, y = _a_hit(page)
    page.mouse.click(x, y)
    page.wait_for_function(f"window.latte.editor.selectedId === {box_id!r}")
    assert page.evaluate("document.querySelector('#camera select.camera-pick').value") == "left"
    assert page.evaluate("[...document.querySelectorAll('.camera-strip .thumb')].map(b => b.dataset.camera)") == [
        "front", "right"]

    page.locator("#viewer canvas").focus()
    page.keyboard.press("k")  # enlarged over the 3D view
    page.wait_for_function("document.querySelector('#camera .image-wrap').classList.contains('enlarged')")
    width = page.evaluate("document.querySelector('#camera .image-wrap').getBoundingClientRect().width")
    assert width > 1000  # at 1600 x 900: the image at most 96 % of the width, 80 % of the height
    ARTIFACTS.mkdir(exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / "cameras_enlarged.png"))
    box_id, x, y = _a_hit(page)
    page.mouse.click(x, y)  # boxes are picked in the enlarged image too
    page.wait_for_function(f"window.latte.editor.selectedId === {box_id!r}")
    page.keyboard.press("Escape")
    page.wait_for_function("!document.querySelector('#camera .image-wrap').classList.contains('enlarged')")

    page.keyboard.press("n")  # the camera picked stays with the next frame
    page.wait_for_function("window.latte.editor.frame === '000001' && window.latte.camera.image.complete")
    assert page.evaluate("window.latte.camera.current") == "left"
    page.screenshot(path=str(ARTIFACTS / "cameras_strip.png"))
    assert not [e for e in page.errors if "status of 422" not in e]


def test_a_frame_without_images_disables_the_camera_buttons(page, serve, tmp_path):
    from latte.synthetic import write_raw_sequence

    drive = write_raw_sequence([make_scene(seed=2)], tmp_path / "d")
    for png in (drive / "image_02" / "data").glob("*.png"):
        png.unlink()
    server = serve(tmp_path / "d")
    page.goto(server["url"] + "/")
    page.wait_for_function("window.latte && window.latte.viewer.count > 0")
    page.wait_for_function("document.querySelector('button.show-masks').disabled")
    assert page.evaluate("document.querySelector('button.show-crop').disabled")
    assert page.evaluate("document.querySelector('#camera button.enlarge').disabled")
    assert page.evaluate("document.querySelector('.camera-strip').hidden")
