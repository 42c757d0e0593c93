import json

import numpy as np
import pytest
from PIL import Image
from pycocotools import mask as coco_mask

from latte.dataset import Dataset, load_calibration, load_points
from latte.fusion.labels import vote_label
from latte.fusion.projection import FusionConfig, dominant_depth, point_instances, project_points
from latte.geometry import Box3D
from latte.labels.kitti import object_to_box, read_label_file
from latte.segmentation.base import Instance
from latte.segmentation.precomputed import InstancesFileError, load_instances
from latte.synthetic import make_scene


def test_precomputed_polygons_and_rle_decode(tmp_path):
    mask = np.zeros((40, 60), dtype=bool)
    mask[10:30, 5:25] = True
    rle = coco_mask.encode(np.asfortranarray(mask.astype(np.uint8)))
    rle["counts"] = rle["counts"].decode()
    doc = {"categories": [{"id": 1, "name": "car"}, {"id": 2, "name": "person"}], "annotations": [
        {"id": 1, "category_id": 1, "segmentation": [[5, 10, 25, 10, 25, 30, 5, 30]], "score": 0.9},
        {"id": 2, "category_id": 2, "segmentation": rle, "score": 0.95},
        {"id": 3, "category_id": 2, "segmentation": rle, "score": 0.2},
    ]}
    path = tmp_path / "000000.json"
    path.write_text(json.dumps(doc))
    polygon, from_rle = load_instances(path, (60, 40), min_score=0.5)
    assert polygon.class_name == "car" and from_rle.class_name == "person"
    assert np.array_equal(from_rle.mask, mask)
    assert (polygon.mask & mask).sum() / (polygon.mask | mask).sum() > 0.9
    assert from_rle.box == (5.0, 10.0, 25.0, 30.0)
    path.write_text("{}")
    with pytest.raises(InstancesFileError, match="cannot read"):
        load_instances(path, (60, 40))


def test_dominant_depth_keeps_the_object_in_front():
    depths = np.array([20.1, 20.3, 20.2, 20.4, 45.0, 45.2, 45.1, 45.3, 45.5, 45.8])
    assert dominant_depth(depths, FusionConfig()).tolist() == [True] * 4 + [False] * 6


def test_synthetic_masks_land_on_their_objects():
    scene = make_scene(3)
    instances, owners = [], []
    for obj_id, mask in scene.masks.items():
        ys, xs = np.nonzero(mask)
        instances.append(Instance(mask, "car", 1.0, (xs.min(), ys.min(), xs.max(), ys.max())))
        owners.append(obj_id)
    ids = point_instances(scene.points, scene.calibration, (1242, 375), instances, ground=scene.ground_truth)
    _, _, _, in_view = project_points(scene.points, scene.calibration, (1242, 375))
    for k, obj_id in enumerate(owners):
        mine = (scene.point_ids == obj_id) & in_view
        if mine.sum() >= 30:
            assert (ids[mine] == k).mean() > 0.8  # the camera sits 0.27 m ahead: edges differ a little
        assert (scene.point_ids[ids == k] == obj_id).mean() > 0.95  # what the instance took is the object


def test_real_label_boxes_project_into_their_2d_boxes_and_vote_their_class(kitti_object):
    """2D label boxes as rectangular masks: calibration and projection, then the class vote."""
    dataset = Dataset.discover(kitti_object)
    shares, right, total = [], 0, 0
    for ref in dataset.sequence("object-training").frames:
        calib = load_calibration(ref)
        points = load_points(ref.velodyne)
        with Image.open(ref.image) as image:
            size = image.size
        objects = [o for o in read_label_file(ref.label) if not o.is_dontcare]
        instances = []
        for obj in objects:
            mask = np.zeros((size[1], size[0]), dtype=bool)
            left, top, r, b = obj.bbox
            mask[int(top):int(np.ceil(b)), int(left):int(np.ceil(r))] = True
            instances.append(Instance(mask, obj.type.lower(), 1.0, obj.bbox))
        cols, rows, _, in_view = project_points(points, calib, size)
        ids = point_instances(points, calib, size, instances)
        for obj in objects:
            box = object_to_box(obj, calib)
            inside = box.contains(points) & in_view
            left, top, r, b = obj.bbox
            shares.append((obj.type, np.mean((cols[inside] >= left - 1) & (cols[inside] <= r + 1)
                                             & (rows[inside] >= top - 1) & (rows[inside] <= b + 1))))
            vote = vote_label(box, points, in_view, ids, instances, (cols, rows))
            if vote.in_fov:
                total += 1
                right += vote.label == (obj.type if obj.type != "Misc" else None)  # "misc" maps to no class
    # A vehicle's hand-drawn rectangle holds its 3D box's points; a walking person's is drawn round
    # the body, and up to 11 % of the points of its looser 3D box (arms, a stride) fall beside it
    # (000015's people at 24 m: 0.89 and 0.886).
    assert min(share for kind, share in shares if kind in ("Car", "Van", "Truck")) >= 0.95
    assert min(share for _, share in shares) >= 0.85
    # 18 of 18: the far car of 000006, whose rectangle's points an unlabelled object in front
    # takes, is voted by the points its rectangle sees behind that object.
    assert right / total >= 0.95


def test_a_box_out_of_view_has_no_label():
    scene = make_scene(0)
    behind = Box3D((-15.0, 0.0, -1.0), (4, 2, 1.5), 0.0)
    _, _, _, in_view = project_points(scene.points, scene.calibration, (1242, 375))
    vote = vote_label(behind, scene.points, in_view, np.full(len(scene.points), -1), [])
    assert vote.in_fov is False and vote.label is None


def test_fast_projection_matches_the_calibration():
    scene = make_scene(1)
    cols, rows, depth, in_view = project_points(scene.points, scene.calibration, (1242, 375))
    uv, ref_depth = scene.calibration.project_velo(scene.points)
    expected = scene.calibration.in_image(uv, ref_depth, 1242, 375)
    assert (in_view != expected).sum() <= 5  # float32 against float64, at the image border
    both = in_view & expected
    assert np.abs(cols[both] - np.floor(uv[both, 0])).max() <= 1
    assert np.allclose(depth, ref_depth, atol=1e-3)
