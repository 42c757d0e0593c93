import numpy as np
import pytest

from latte.dataset import Dataset, load_calibration, load_points
from latte.frame import prepare_frame
from latte.geometry import bev_iou, iou_3d
from latte.labels.kitti import object_to_box, read_label_file
from latte.oneclick import NoObjectError, fit_yaw, one_click
from latte.synthetic import make_scene


def _index(points):
    return prepare_frame(points).index


def _click_near_centre(index, box):
    """The non-ground point nearest a box's centre, as the quality protocol clicks."""
    xyz = index.object_xyz
    return xyz[np.argmin(np.linalg.norm(xyz - np.asarray(box.center), axis=1))]


def test_fit_yaw_recovers_an_l_shape():
    rng = np.random.default_rng(0)
    yaw = 0.4
    c, s = np.cos(yaw), np.sin(yaw)
    # The two faces a sensor at the origin sees of a 4 x 1.8 box centred at (12, 6).
    u = np.concatenate([rng.uniform(-2, 2, 200), np.full(80, -2.0)])
    v = np.concatenate([np.full(200, -0.9), rng.uniform(-0.9, 0.9, 80)])
    xy = np.column_stack([12 + c * u - s * v, 6 + s * u + c * v])
    for criterion in ("closeness", "variance"):
        theta = fit_yaw(xy, criterion=criterion)
        assert min(abs(theta - yaw), abs(theta - yaw + np.pi / 2)) < np.radians(2), criterion


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_synthetic_objects_get_tight_boxes(seed):
    scene = make_scene(seed)
    index = _index(scene.points)
    ious = {}
    for obj in scene.objects:
        if not obj.is_object or np.count_nonzero(scene.point_ids == obj.id) < 50:
            continue
        result = one_click(index, _click_near_centre(index, obj.box))
        ious.setdefault(obj.label, []).append(bev_iou(result.box, obj.box))
        share = np.isin(result.point_indices, np.flatnonzero(scene.point_ids == obj.id)).mean()
        assert share > 0.9, (obj.label, share)  # the cluster is the object, not its surroundings
    vehicles = ious.get("Car", []) + ious.get("Van", [])
    assert vehicles and np.mean(vehicles) >= 0.7, ious


@pytest.mark.parametrize("seed", [0, 1, 3])
def test_well_seen_cars_match_truth(seed):
    scene = make_scene(seed)
    index = _index(scene.points)
    cars = [o for o in scene.objects if o.label == "Car" and np.count_nonzero(scene.point_ids == o.id) > 400]
    assert cars
    for car in cars:
        box = one_click(index, _click_near_centre(index, car.box)).box
        assert iou_3d(box, car.box) > 0.65
        assert box.size[2] == pytest.approx(car.box.size[2], abs=0.15)


def test_ground_click_is_refused():
    scene = make_scene(0)
    index = _index(scene.points)
    ground_point = scene.points[np.flatnonzero(index.ground)[0], :3]
    with pytest.raises(NoObjectError, match="ground"):
        one_click(index, ground_point)


def test_empty_space_is_refused():
    index = _index(make_scene(0).points)
    with pytest.raises(NoObjectError, match="no point within"):
        one_click(index, np.array([0.0, 0.0, 30.0]))


def test_a_lone_point_is_refused():
    rng = np.random.default_rng(3)
    ground = np.column_stack([rng.uniform(-20, 20, (5000, 2)), np.full(5000, -1.7), np.zeros(5000)])
    lone = np.array([[5.0, 5.0, -0.5, 0.0]])
    index = _index(np.vstack([ground, lone]).astype(np.float32))
    with pytest.raises(NoObjectError, match="no object there"):
        one_click(index, lone[0, :3])


def test_real_cars_quality(kitti_object):
    """Cars with >= 50 points: mean BEV IoU and 3D IoU against the KITTI labels."""
    seq = next(iter(Dataset.discover(kitti_object).sequences.values()))
    bev, iou3 = [], []
    for ref in seq.frames:
        points = load_points(ref.velodyne)
        calib = load_calibration(ref)
        index = _index(points)
        for obj in read_label_file(ref.label):
            if obj.type != "Car":
                continue
            box = object_to_box(obj, calib)
            if np.count_nonzero(box.contains(points)) < 50:
                continue
            try:
                fitted = one_click(index, _click_near_centre(index, box)).box
                bev.append(bev_iou(fitted, box))
                iou3.append(iou_3d(fitted, box))
            except NoObjectError:
                bev.append(0.0)
                iou3.append(0.0)
    assert len(bev) == 6
    assert np.mean(iou3) >= 0.60
    assert np.mean(bev) >= 0.75
