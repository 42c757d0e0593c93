"""Point labels painted in the page with the real mouse: the brush (front surface), a filled cluster,
one undo step a stroke; saved, reloaded, exported as SemanticKITTI and read back with numpy."""

from __future__ import annotations

import io
import urllib.request
import zipfile
from pathlib import Path

import numpy as np
from pagehelpers import FRAME0, SEQ, _best_car, _drag, _lasso, _open, _truth

from latte.annotation import BoxAnnotation
from latte.dataset import Dataset
from latte.exchange.semantic import masks_of
from latte.frame import read_frame
from latte.geometry import Box3D
from latte.point_labels import first_pass

ARTIFACTS = Path(__file__).resolve().parents[2] / "test-artifacts"


def _painted(page):
    return page.evaluate("window.latte.editor.painted ? [...window.latte.editor.painted.entries()] : []")


def _screen(page, xyz):
    p = page.evaluate("p => window.latte.viewer.projectToScreen(p)", [float(v) for v in xyz])
    return p["x"], p["y"]


def test_paint_fill_undo_save_reload_and_export(page, server, page_data):
    objects, ids, points = _truth(page_data)
    car, _ = _best_car(page_data)
    store = server["app"].extensions["latte"].store
    store.save(SEQ, FRAME0, 0, [BoxAnnotation("car", Box3D(car["center"], car["size"], car["yaw"]), "Car", track_id=4)])
    _open(page, server)
    page.locator("#viewer canvas").focus()
    page.keyboard.press("l")
    page.wait_for_function("window.latte.viewer.painting && window.latte.viewer.colourMode === 'labels'")
    page.wait_for_function("document.querySelector('#point-labels .summary').textContent.includes('painted')")
    wall = max((o for o in objects if o["label"] == "Wall"), key=lambda o: np.count_nonzero(ids == o["id"]))
    mine = points[ids == wall["id"], :3]
    page.evaluate("b => window.latte.viewer.frameBox(b)",
                  {"center": wall["center"], "size": wall["size"], "yaw": wall["yaw"]})
    page.wait_for_timeout(150)
    page.select_option("#point-labels select.paint-class", "50")  # building
    a, b = mine[np.argmin(mine[:, 1])], mine[np.argmax(mine[:, 1])]
    start, end = _screen(page, (a + b) / 2 * 0.9 + a * 0.1), _screen(page, (a + b) / 2 * 0.9 + b * 0.1)
    _drag(page, start, end)
    painted = _painted(page)
    assert len(painted) > 20 and all(v == [50, 0] for _, v in painted)
    assert np.all(ids[[k for k, _ in painted]] == wall["id"])  # the wall's own points, nothing behind it
    page.keyboard.press("Control+z")  # the stroke is one step
    assert _painted(page) == []
    page.keyboard.press("Control+Shift+z")
    assert len(_painted(page)) == len(painted)

    pole = max((o for o in objects if o["label"] == "Pole"), key=lambda o: np.count_nonzero(ids == o["id"]))
    top = points[ids == pole["id"]]
    top = top[np.argmax(top[:, 2]), :3]
    page.evaluate("b => window.latte.viewer.frameBox(b)", {"center": pole["center"], "size": [2, 2, 2], "yaw": 0})
    page.wait_for_timeout(150)
    page.select_option("#point-labels select.paint-class", "80")  # pole
    page.keyboard.down("Alt")
    page.mouse.click(*_screen(page, top))
    page.keyboard.up("Alt")
    page.wait_for_function("document.querySelector('#status').textContent.includes('Filled')")
    poles = [k for k, v in _painted(page) if v[0] == 80]
    assert len(poles) > 10 and np.mean(ids[poles] == pole["id"]) > 0.9
    # A lasso (Ctrl+drag) around the cyclist: every point inside it, one step.
    cyclist = max((o for o in objects if o["label"] == "Cyclist"), key=lambda o: np.count_nonzero(ids == o["id"]))
    page.evaluate("b => window.latte.viewer.frameBox(b)", {"center": cyclist["center"], "size": [3, 3, 2], "yaw": 0})
    page.wait_for_timeout(150)
    seen = np.array([_screen(page, q) for q in points[ids == cyclist["id"], :3]])
    (x0, y0), (x1, y1) = seen.min(axis=0) - 6, seen.max(axis=0) + 6
    page.select_option("#point-labels select.paint-class", "70")  # vegetation, to tell it from the rest
    before = len(_painted(page))
    _lasso(page, x0, y0, x1, y1)
    lassoed = [k for k, v in _painted(page) if v[0] == 70]
    assert np.count_nonzero(ids[lassoed] == cyclist["id"]) >= 0.9 * np.count_nonzero(ids == cyclist["id"])
    page.keyboard.press("Control+z")
    assert len(_painted(page)) == before  # one step
    page.select_option("#point-labels select.label-colour", "instance")
    page.check("#point-labels input.dim-labelled")
    ARTIFACTS.mkdir(exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / "paint_labels.png"))
    page.uncheck("#point-labels input.dim-labelled")
    page.keyboard.press("Control+s")
    page.wait_for_function("!window.latte.editor.dirty")
    expected = dict((k, v) for k, v in _painted(page))

    _open(page, server)  # reloaded: the painted points came back
    page.locator("#viewer canvas").focus()
    page.keyboard.press("l")
    page.wait_for_function("window.latte.editor.painted && window.latte.editor.painted.size > 0")
    assert dict((k, v) for k, v in _painted(page)) == expected
    with urllib.request.urlopen(f"{server['url']}/api/sequences/{SEQ}/export?format=semantickitti") as response:
        files = zipfile.ZipFile(io.BytesIO(response.read()))
    labels = np.frombuffer(files.read(f"labels/{FRAME0}.label"), dtype="<u4")
    semantic, instance = labels & 0xFFFF, labels >> 16
    dataset = Dataset.discover(page_data)
    frame = read_frame(dataset.frame(SEQ, FRAME0).velodyne)
    seq = dataset.sequence(SEQ)
    masks = masks_of(seq, seq.frame(FRAME0), frame)  # the demo's masks file: the first pass's third source
    base_sem, base_ins = first_pass(frame.points, frame.ground, store.load(SEQ, FRAME0).boxes, masks)
    for k, (sem, ins) in expected.items():
        assert semantic[k] == sem and instance[k] == ins
    others = np.ones(len(labels), bool)
    others[list(expected)] = False
    assert np.array_equal(semantic[others], base_sem[others]) and np.array_equal(instance[others], base_ins[others])
    in_car = Box3D(car["center"], car["size"], car["yaw"]).contains(frame.points[:, :3].astype(np.float64)) & others
    assert in_car.sum() > 100 and np.all(semantic[in_car] == 10) and np.all(instance[in_car] == 5)  # track 4 + 1
    assert not [e for e in page.errors if "status of 422" not in e]
