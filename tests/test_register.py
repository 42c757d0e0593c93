"""Following a tracked object by its own points: registration, the slide of a track seen once, and
what counts as beside its box (latte.tracking.register, latte.tracking.slide)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from latte.annotation import BoxAnnotation
from latte.frame import prepare_frame
from latte.geometry import Box3D
from latte.tracking.config import DEFAULT_TRACKING
from latte.tracking.propagate import propagate
from latte.tracking.register import object_points, points_around, register
from latte.tracking.slide import slide

CONFIG = DEFAULT_TRACKING.register
FLOOR = -1.73  # the ground's height under the sensor


def _car_surfaces(rng, box: Box3D, rear: bool = True) -> np.ndarray:
    """Points on the faces of ``box`` a sensor at the origin sees (its -y side, and its -x end where
    ``rear``), 3 cm of noise; the box stands on the floor."""
    lx, ly, _ = box.size
    side = np.c_[rng.uniform(-lx / 2, lx / 2, 600), np.full(600, -ly / 2), rng.uniform(0.25, 1.4, 600)]
    parts = [side]
    if rear:
        parts.append(np.c_[np.full(250, -lx / 2), rng.uniform(-ly / 2, ly / 2, 250), rng.uniform(0.25, 1.4, 250)])
    local = np.vstack(parts) + rng.normal(0, 0.01, (sum(len(p) for p in parts), 3))
    c, s = math.cos(box.yaw), math.sin(box.yaw)
    xy = local[:, :2] @ np.array([[c, s], [-s, c]]) + box.center[:2]
    return np.c_[xy, local[:, 2] + FLOOR]


def _index(rng, *parts):
    ground = np.c_[rng.uniform(0, 30, 20000), rng.uniform(-10, 12, 20000), rng.normal(FLOOR, 0.01, 20000)]
    xyz = np.vstack([*parts, ground])
    return prepare_frame(np.c_[xyz, np.zeros(len(xyz))].astype(np.float32)).index


def _car(x: float, y: float = 4.0, yaw: float = 0.0) -> Box3D:
    return Box3D((x, y, FLOOR + 0.75), (4.2, 1.8, 1.5), yaw)


def test_registration_recovers_a_rigid_motion():
    """A car turned 0.04 rad and moved 0.3 m on, 0.1 m across (its faces sampled afresh, as the next
    scan's rings hit them elsewhere) is found from where it was, within 3 cm and 0.01 rad."""
    rng = np.random.default_rng(1)
    before, after = _car(12.0), Box3D((12.3, 4.1, FLOOR + 0.75), (4.2, 1.8, 1.5), 0.04)
    shape = object_points(_index(rng, _car_surfaces(rng, before)), before, CONFIG)
    assert CONFIG.max_shape_points // 2 < len(shape) <= CONFIG.max_shape_points  # thinned
    found = register(shape, before, before, _index(rng, _car_surfaces(rng, after)), config=CONFIG)
    assert found is not None and found.inliers >= CONFIG.still_inliers
    assert math.dist(found.box.center[:2], after.center[:2]) < 0.03
    assert abs(found.box.yaw - after.yaw) < 0.01 and found.box.size == before.size


def test_a_car_seen_once_that_drove_on_is_found_by_sliding_its_points(monkeypatch):
    """Seen once, a car that drove 1.6 m on: registered from where it was, its side finds its place
    but its rear does not; slid along its heading, its points fit best where it came to, and it is
    registered from there with no re-fit (no one-click)."""
    import latte.tracking.propagate as module

    rng = np.random.default_rng(2)
    before = _car(12.0)
    first = _index(rng, _car_surfaces(rng, before))
    second = _index(rng, _car_surfaces(rng, _car(13.6)))
    start = slide(object_points(first, before, CONFIG), before, before, second, 3.0, 0.6, CONFIG.low_cut)
    assert start is not None and abs(start.center[0] - 13.6) <= 0.1 and abs(start.center[1] - 4.0) <= 0.1

    def no_refit(*args, **kwargs):
        raise AssertionError("re-fitted")

    monkeypatch.setattr(module, "refit", no_refit)
    tracks = {1: (BoxAnnotation("b1", before, "Car", track_id=1, verified=True), [(0.0, before)])}
    shapes = {1: (before, object_points(first, before, CONFIG), points_around(first, before, CONFIG))}
    result = propagate(tracks, 0.1, second, [], shapes=shapes)
    (box,) = [b.box for b in result.boxes]
    assert result.registered == 1
    assert abs(box.center[0] - 13.6) < 0.05 and abs(box.center[1] - 4.0) < 0.05, box


def test_a_side_along_a_longer_flat_face_does_not_slide():
    """A car's side alone, beside a facade in its line: it fits as well at every shift along, so no
    shift stands clear and the slide gives nothing (the re-fit decides)."""
    rng = np.random.default_rng(3)
    before = _car(12.0)
    shape = object_points(_index(rng, _car_surfaces(rng, before, rear=False)), before, CONFIG)
    facade = np.c_[rng.uniform(4.0, 20.0, 4000), np.full(4000, 3.1), rng.uniform(FLOOR + 0.25, FLOOR + 1.4, 4000)]
    assert slide(shape, before, before, _index(rng, facade), 3.0, 0.6, CONFIG.low_cut) is None


@pytest.mark.parametrize("hedge_before", [True, False])
def test_what_stood_beside_the_box_before_is_no_place_the_object_moved_onto(hedge_before):
    """A parked car with a hedge 0.4 m beyond its far side: registered where it was, the hedge lies
    beside its box, so alone the registration does not say it is plainly there.  Where the hedge
    stood there in the frame the car's points are from, it is no place the car moved onto; where it
    was not (something came), it still counts."""
    rng = np.random.default_rng(4)
    car = _car(12.0)
    hedge = np.c_[rng.uniform(9.5, 14.5, 400), rng.uniform(5.3, 5.5, 400), rng.uniform(FLOOR + 0.3, FLOOR + 1.2, 400)]
    first = _index(rng, _car_surfaces(rng, car), *([hedge] if hedge_before else []))
    second = _index(rng, _car_surfaces(rng, car), hedge + rng.normal(0, 0.02, hedge.shape))
    found = register(object_points(first, car, CONFIG), car, car, second, config=CONFIG)
    assert found is not None and found.inliers >= CONFIG.still_inliers and found.beside > 100
    assert not found.plainly_there(CONFIG)
    around = points_around(first, car, CONFIG)
    assert found.plainly_there(CONFIG, around) == hedge_before
