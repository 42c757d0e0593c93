"""Point labels painted with the real mouse on a real KITTI frame (its label_2 boxes imported): a brush
stroke, a lasso and a filled cluster, saved, reloaded, exported as SemanticKITTI and read back with
numpy: the painted points carry their class, the boxes' points their box's class and instance, and
nothing else changed."""

from __future__ import annotations

import io
import urllib.request
import zipfile

import numpy as np
from pagehelpers import _drag, _lasso

from latte.exchange import import_sequence
from latte.frame import read_frame
from latte.point_labels import SEMANTIC_KITTI, first_pass

FRAME = "000010"  # nine cars and a pedestrian, the nearest cars 5 and 12 m ahead
BUILDING, VEGETATION, OTHER_VEHICLE = 50, 70, 20


def _painted(page):
    return dict((k, tuple(v)) for k, v in page.evaluate(
        "window.latte.editor.painted ? [...window.latte.editor.painted.entries()] : []"))


def _screen(page, xyz):
    p = page.evaluate("p => window.latte.viewer.projectToScreen(p)", [float(v) for v in xyz])
    return p["x"], p["y"]


def _open(page, url, seq):
    page.goto(f"{url}/?seq={seq}&frame={FRAME}")
    page.wait_for_function("window.latte && window.latte.viewer.count > 0 && window.latte.timings.firstRender",
                           timeout=30000)
    page.locator("#viewer canvas").focus()
    page.keyboard.press("l")
    page.wait_for_function("document.querySelector('#point-labels .summary').textContent.includes('painted')")


def test_paint_a_real_kitti_frame_save_reload_and_export(page, serve, kitti_object):
    server = serve(kitti_object)
    state = server["app"].extensions["latte"]
    seq = next(iter(state.dataset.sequences.values()))
    import_sequence(state.dataset, state.store, seq.id, "kitti")
    boxes = state.store.load(seq.id, FRAME).boxes
    scan = read_frame(seq.frame(FRAME).velodyne)
    xyz = scan.points[:, :3].astype(np.float64)
    _open(page, server["url"], seq.id)

    box = page.locator("#viewer canvas").bounding_box()
    page.keyboard.press("4")
    page.keyboard.press("8")  # a class picked by its id typed
    assert page.input_value("#point-labels select.paint-class") == "48"
    page.keyboard.press("5")
    page.keyboard.press("0")
    assert page.input_value("#point-labels select.paint-class") == str(BUILDING)
    y = box["y"] + box["height"] * 0.4
    _drag(page, (box["x"] + box["width"] * 0.15, y), (box["x"] + box["width"] * 0.35, y), steps=20)
    brushed = _painted(page)
    assert len(brushed) > 20 and set(brushed.values()) == {(BUILDING, 0)}

    page.select_option("#point-labels select.paint-class", str(VEGETATION))
    x0, y0 = box["x"] + box["width"] * 0.6, box["y"] + box["height"] * 0.55
    x1, y1 = box["x"] + box["width"] * 0.8, box["y"] + box["height"] * 0.75
    _lasso(page, x0, y0, x1, y1)
    lassoed = {k for k, v in _painted(page).items() if v[0] == VEGETATION}
    assert len(lassoed) > 20
    seen = np.array([_screen(page, xyz[k]) for k in sorted(lassoed)[:200]])
    assert np.all((seen[:, 0] >= x0 - 1) & (seen[:, 0] <= x1 + 1) & (seen[:, 1] >= y0 - 1) & (seen[:, 1] <= y1 + 1))
    page.keyboard.press("Control+z")  # the lasso is one step
    assert not any(v[0] == VEGETATION for v in _painted(page).values())
    page.keyboard.press("Control+Shift+z")

    # Alt+click fills one-click's cluster: the car 12 m ahead, as another vehicle, one new instance
    car = min((b for b in boxes if b.label == "Car" and b.box.center[0] > 9), key=lambda b: b.box.center[0])
    inside = car.box.contains(xyz)
    high = np.nonzero(inside & (xyz[:, 2] > car.box.center[2]))[0]
    top = high[np.argmin(np.linalg.norm(xyz[high] - np.asarray(car.box.center), axis=1))]
    page.evaluate("b => window.latte.viewer.frameBox(b)",
                  {"center": list(car.box.center), "size": list(car.box.size), "yaw": car.box.yaw})
    page.wait_for_timeout(150)
    page.select_option("#point-labels select.paint-class", str(OTHER_VEHICLE))
    page.keyboard.down("Alt")
    page.mouse.click(*_screen(page, xyz[top]))
    page.keyboard.up("Alt")
    page.wait_for_function("document.querySelector('#status').textContent.includes('Filled')")
    now = _painted(page)
    filled = [k for k, v in now.items() if v[0] == OTHER_VEHICLE]
    assert len(filled) > 30 and np.mean(inside[filled]) > 0.9
    assert len({now[k][1] for k in filled}) == 1 and now[filled[0]][1] > 0  # one new instance

    page.keyboard.press("Control+s")
    page.wait_for_function("!window.latte.editor.dirty")
    expected = _painted(page)
    _open(page, server["url"], seq.id)  # reloaded: the painted points came back
    page.wait_for_function("window.latte.editor.painted && window.latte.editor.painted.size > 0")
    assert _painted(page) == expected

    with urllib.request.urlopen(f"{server['url']}/api/sequences/{seq.id}/export?format=semantickitti") as response:
        files = zipfile.ZipFile(io.BytesIO(response.read()))
    labels = np.frombuffer(files.read(f"labels/{FRAME}.label"), dtype="<u4")
    semantic, instance = labels & 0xFFFF, labels >> 16
    assert len(labels) == len(scan.points)
    for k, (sem, ins) in expected.items():
        assert semantic[k] == sem and instance[k] == ins
    others = np.ones(len(labels), bool)
    others[list(expected)] = False
    base_sem, base_ins = first_pass(scan.points, scan.ground, boxes, None, SEMANTIC_KITTI)
    assert np.array_equal(semantic[others], base_sem[others]) and np.array_equal(instance[others], base_ins[others])
    for b in boxes:  # each labelled box's unpainted points: its class and one instance of its own
        mine = b.box.contains(xyz) & others
        if b.label in ("Car", "Pedestrian") and mine.sum() > 30:
            assert np.all(semantic[mine] == SEMANTIC_KITTI.classes[b.label])
            assert len(set(instance[mine].tolist())) == 1 and instance[mine][0] > 0
    assert not [e for e in page.errors if "status of 422" not in e]
