"""The static world painted in the page with the real mouse: W swaps the scan for the aggregated
stretch, a brush stroke across a wall is one undo step there, boxes cannot be edited meanwhile, Ctrl+S
saves it, and the next frame's points on that wall carry the class."""

from __future__ import annotations

import base64
import json
import time
import urllib.request
from pathlib import Path

import numpy as np
from pagehelpers import FRAME1, SEQ, _drag, _open, _truth

ARTIFACTS = Path(__file__).resolve().parents[2] / "test-artifacts"
BUILDING = 50


def _screen(page, xyz):
    p = page.evaluate("p => window.latte.viewer.projectToScreen(p)", [float(v) for v in xyz])
    return p["x"], p["y"]


def _world_painted(page):
    return page.evaluate("window.latte.world.target ? [...window.latte.world.target.painted.entries()] : []")


def _poses_ready(url):
    for _ in range(120):
        with urllib.request.urlopen(f"{url}/api/sequences/{SEQ}/poses") as response:
            if response.status == 200:
                return
        time.sleep(0.5)
    raise AssertionError("the poses were never computed")


def test_paint_the_world_once_and_the_next_scan_carries_it(page, server, page_data):
    _poses_ready(server["url"])
    objects, ids, points = _truth(page_data)
    _open(page, server)
    scan_count = page.evaluate("window.latte.viewer.count")
    page.locator("#viewer canvas").focus()
    page.keyboard.press("w")
    page.wait_for_function("window.latte.world.active && window.latte.viewer.painting", timeout=30000)
    assert page.evaluate("window.latte.viewer.count") != scan_count
    assert page.get_attribute("#point-labels button.world", "aria-pressed") == "true"
    assert "static world of 3 scans" in page.text_content("#status")

    wall = max((o for o in objects if o["label"] == "Wall"), key=lambda o: np.count_nonzero(ids == o["id"]))
    mine = points[ids == wall["id"], :3]
    page.evaluate("b => window.latte.viewer.frameBox(b)",
                  {"center": wall["center"], "size": wall["size"], "yaw": wall["yaw"]})
    page.wait_for_timeout(150)
    page.select_option("#point-labels select.paint-class", str(BUILDING))
    a, b = mine[np.argmin(mine[:, 1])], mine[np.argmax(mine[:, 1])]
    start, end = _screen(page, (a + b) / 2 * 0.9 + a * 0.1), _screen(page, (a + b) / 2 * 0.9 + b * 0.1)
    _drag(page, start, end)
    painted = _world_painted(page)
    assert len(painted) > 20 and all(v == [BUILDING, 0] for _, v in painted)
    world_points = np.array(page.evaluate("Array.from(window.latte.viewer.points)"), dtype=np.float32).reshape(-1, 4)
    near_wall = np.array([np.min(np.linalg.norm(mine - world_points[k, :3], axis=1)) for k, _ in painted])
    assert np.mean(near_wall < 0.15) > 0.9  # the wall's own points, not what is behind it
    page.keyboard.press("Control+z")  # a stroke is one step of the world's own history
    assert _world_painted(page) == []
    page.keyboard.press("Control+Shift+z")
    assert len(_world_painted(page)) == len(painted)
    boxes = page.evaluate("window.latte.editor.boxes.length")
    page.keyboard.press("o")  # proposals would add boxes: refused while the world is shown
    page.wait_for_function("document.querySelector('#status').textContent.includes('edited on the scan')",
                           timeout=30000)
    assert page.evaluate("window.latte.editor.boxes.length") == boxes
    ARTIFACTS.mkdir(exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / "paint_world.png"))
    page.keyboard.press("Control+s")
    page.wait_for_function("document.querySelector('#status').textContent.includes('Saved the static world')")
    coarse = page.evaluate("window.latte.world.world.stretch.voxel")
    page.select_option("#point-labels select.world-voxel", "0.1")  # finer: the same stretch, the stroke kept
    page.wait_for_function("window.latte.world.active && window.latte.world.world.stretch.voxel === 0.1")
    assert coarse >= 0.1 and len(_world_painted(page)) >= len(painted)

    page.keyboard.press("w")  # back to the scan: its points, its labels with the world's
    page.wait_for_function("!window.latte.world.active")
    assert page.evaluate("window.latte.viewer.count") == scan_count and page.evaluate("window.latte.viewer.painting")
    page.wait_for_function(f"window.latte.labels.firstPass?.semantic.includes({BUILDING})")

    page.keyboard.press("w")  # a stroke left unsaved, then the next frame: the world is saved first
    page.wait_for_function("window.latte.world.active")
    page.select_option("#point-labels select.paint-class", "70")
    box = page.locator("#viewer canvas").bounding_box()
    _drag(page, (box["x"] + box["width"] * 0.3, box["y"] + box["height"] * 0.8),
          (box["x"] + box["width"] * 0.7, box["y"] + box["height"] * 0.8))
    assert page.evaluate("window.latte.world.target.dirty")
    page.keyboard.press("n")
    page.wait_for_function(f"window.latte.editor.frame === '{FRAME1}' && !window.latte.world.active")
    with urllib.request.urlopen(f"{server['url']}/api/frames/{SEQ}/{FRAME1}/world") as response:
        assert json.loads(response.read())["revision"] == 2
    page.wait_for_function("window.latte.labels.firstPass?.semantic.includes(70)")

    _, ids1, points1 = _truth(page_data, FRAME1)
    body = json.dumps({}).encode()
    request = urllib.request.Request(f"{server['url']}/api/frames/{SEQ}/{FRAME1}/point_labels", data=body,
                                     headers={"Content-Type": "application/json"}, method="POST")
    with urllib.request.urlopen(request) as response:
        answer = json.loads(response.read())
    semantic = np.frombuffer(base64.b64decode(answer["first_pass"]["semantic"]), dtype="<u2")
    on_wall = ids1 == wall["id"]
    assert len(semantic) == len(points1)
    labelled = semantic == BUILDING
    assert labelled.sum() > 20 and np.mean(on_wall[labelled]) > 0.9  # the next scan: its wall points, no others
    assert not [e for e in page.errors if "status of 422" not in e]
