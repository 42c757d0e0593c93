"""What the page tests share: the synthetic recording's ids and truth, and how a person opens a frame
and one-clicks an object (the mouse, with `a` held)."""

from __future__ import annotations

import json

import numpy as np

from latte.geometry import Box3D

SEQ = "2000_01_01_drive_0001_sync"
FRAME0, FRAME1 = "0000000000", "0000000001"


def _truth(page_data, frame=FRAME0):
    drive = page_data / "2000_01_01" / SEQ
    objects = json.loads((drive / "truth" / f"{frame}.json").read_text())["objects"]
    ids = np.load(drive / "truth" / f"{frame}_point_ids.npy")
    points = np.fromfile(drive / "velodyne_points" / "data" / f"{frame}.bin", dtype="<f4").reshape(-1, 4)
    return objects, ids, points


def _open(page, server):
    page.goto(server["url"] + "/")
    page.wait_for_function("window.latte && window.latte.viewer.count > 0 && window.latte.timings.firstRender",
                           timeout=30000)


def _best_car(page_data):
    objects, ids, points = _truth(page_data)
    cars = [o for o in objects if o["label"] == "Car"]
    car = max(cars, key=lambda o: np.count_nonzero(ids == o["id"]))
    mine = points[ids == car["id"], :3]
    box = Box3D(car["center"], car["size"], car["yaw"])
    # A point on the top half of the car, nearest its centre: clearly not ground.
    high = mine[mine[:, 2] > box.center[2]]
    return car, high[np.argmin(np.linalg.norm(high - np.asarray(box.center), axis=1))]


def _one_click(page, xyz):
    page.evaluate("b => window.latte.viewer.frameBox(b)", {"center": list(map(float, xyz)), "size": [4, 2, 1.5],
                                                            "yaw": 0.0})
    page.wait_for_timeout(100)
    target = page.evaluate("p => window.latte.viewer.projectToScreen(p)", list(map(float, xyz)))
    count = page.evaluate("window.latte.editor.boxes.length")
    page.keyboard.down("a")
    page.mouse.click(target["x"], target["y"])
    page.keyboard.up("a")
    return count


def _open_with_a_box(page, server, page_data):
    """Open frame 0 and one-click the best-seen car; return its box."""
    _open(page, server)
    _, point = _best_car(page_data)
    _one_click(page, point)
    page.wait_for_function("window.latte.editor.boxes.length === 1")
    return _boxes(page)[0]


def _boxes(page):
    return page.evaluate("window.latte.editor.boxes")


def _drag(page, start, end, steps: int = 10) -> None:
    """A left drag with the real mouse from ``start`` to ``end`` (client pixels), ``steps`` moves."""
    page.mouse.move(*start)
    page.mouse.down()
    for k in range(1, steps + 1):
        page.mouse.move(start[0] + (end[0] - start[0]) * k / steps, start[1] + (end[1] - start[1]) * k / steps)
    page.mouse.up()


def _lasso(page, x0, y0, x1, y1) -> None:
    """Ctrl+drag around the rectangle (x0, y0)-(x1, y1): the point-label lasso."""
    page.keyboard.down("Control")
    page.mouse.move(x0, y0)
    page.mouse.down()
    for x, y in ((x1, y0), (x1, y1), (x0, y1), (x0, y0 + 1)):
        page.mouse.move(x, y, steps=4)
    page.mouse.up()
    page.keyboard.up("Control")
