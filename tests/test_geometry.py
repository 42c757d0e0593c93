import math

import numpy as np
import pytest

from latte.geometry import Box3D, bev_iou, iou_3d, wrap_angle


def test_wrap_angle_range():
    assert wrap_angle(math.pi) == pytest.approx(math.pi)
    assert wrap_angle(-math.pi) == pytest.approx(math.pi)
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    wrapped = wrap_angle(np.linspace(-10, 10, 101))
    assert np.all(wrapped > -math.pi) and np.all(wrapped <= math.pi)


def test_iou_of_identical_and_disjoint_boxes():
    a = Box3D((0, 0, 0), (4, 2, 1.5), 0.3)
    assert bev_iou(a, a) == pytest.approx(1.0)
    assert iou_3d(a, a) == pytest.approx(1.0)
    assert bev_iou(a, Box3D((10, 0, 0), (4, 2, 1.5), 0.3)) == 0.0


def test_iou_known_half_overlap():
    a = Box3D((0, 0, 0), (2, 2, 2), 0.0)
    b = Box3D((1, 0, 0), (2, 2, 2), 0.0)  # overlaps half of each
    assert bev_iou(a, b) == pytest.approx(1 / 3)
    c = Box3D((1, 0, 1), (2, 2, 2), 0.0)  # and half in height
    assert iou_3d(a, c) == pytest.approx(1 / 7)


def test_footprints_told_apart_without_polygons_are_those_the_polygons_part():
    from shapely.geometry import Polygon

    from latte.geometry import bev_overlap

    rng = np.random.default_rng(0)
    near = 0
    for _ in range(2000):
        a = Box3D(tuple(rng.uniform(-3, 3, 3)), tuple(rng.uniform(0.3, 6, 3)), float(rng.uniform(-4, 4)))
        b = Box3D(tuple(rng.uniform(-3, 3, 3)), tuple(rng.uniform(0.3, 6, 3)), float(rng.uniform(-4, 4)))
        pa, pb = Polygon(a.bev_corners()), Polygon(b.bev_corners())
        inter = pa.intersection(pb).area
        assert bev_iou(a, b) == pytest.approx(inter / (pa.area + pb.area - inter), abs=1e-12)
        assert bev_overlap(a, b) == pytest.approx(inter / min(pa.area, pb.area), abs=1e-12)
        near += inter > 0
    assert 200 < near < 1800  # both kinds of pair were compared
    # corner to corner: the footprints touch at one point only when the centres are a diagonal apart
    a = Box3D((0, 0, 0), (4, 2, 1), 0.0)
    assert bev_iou(a, Box3D((4, 2, 0), (4, 2, 1), 0.0)) == 0.0
    assert bev_iou(a, Box3D((3.9, 1.9, 0), (4, 2, 1), 0.0)) > 0.0


def test_rotated_by_90_degrees_swaps_length_and_width():
    a = Box3D((0, 0, 0), (4, 2, 1), 0.0)
    assert bev_iou(a, Box3D((0, 0, 0), (2, 4, 1), math.pi / 2)) == pytest.approx(1.0)  # the same footprint
    assert bev_iou(a, Box3D((0, 0, 0), (4, 2, 1), math.pi / 2)) == pytest.approx(1 / 3)  # a cross: 4 of 8 + 8 - 4


def test_contains_and_corners():
    box = Box3D((1, 2, 3), (4, 2, 1), math.pi / 4)
    corners = box.corners()
    assert corners.shape == (8, 3)
    assert np.allclose(corners.mean(axis=0), box.center)
    assert box.contains(corners, margin=1e-9).all()
    assert not box.contains(np.array([[1 + 2.5, 2, 3]]))[0]


@pytest.mark.parametrize("bad", [dict(size=(0, 1, 1)), dict(center=(np.nan, 0, 0)), dict(yaw=np.inf)])
def test_box_rejects_bad_values(bad):
    kwargs = dict(center=(0, 0, 0), size=(1, 1, 1), yaw=0.0) | bad
    with pytest.raises(ValueError):
        Box3D(**kwargs)
