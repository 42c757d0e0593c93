"""Boxes by hand: the place route, what a refused one-click offers, duplicates, size-class proposals."""

from __future__ import annotations

import json

import numpy as np
import pytest
from synthetic_data import SYN_SEQ

from latte.dataset import load_points
from latte.frame import prepare_frame
from latte.geometry import Box3D, bev_iou
from latte.oneclick import SIZE_PRIORS, NoObjectError, OneClickConfig, one_click
from latte.placement import place_box
from latte.proposals import propose

FRAME = "0000000000"
BASE = f"/api/frames/{SYN_SEQ}/{FRAME}"


def _frame(synthetic_root):
    drive = synthetic_root / "2000_01_01" / SYN_SEQ
    points = np.fromfile(drive / "velodyne_points" / "data" / f"{FRAME}.bin", dtype="<f4").reshape(-1, 4)
    objects = json.loads((drive / "truth" / f"{FRAME}.json").read_text())["objects"]
    ids = np.load(drive / "truth" / f"{FRAME}_point_ids.npy")
    return points, objects, ids


def _point_of(points, ids, ground, obj):
    mine = np.flatnonzero((ids == obj["id"]) & ~ground)
    high = mine[points[mine, 2] > obj["center"][2]]
    return points[high[len(high) // 2], :3].tolist()


def test_a_placed_box_stands_on_the_ground_model_with_the_prior_height(synthetic_root):
    points, _, _ = _frame(synthetic_root)
    model = prepare_frame(points).ground_model
    box = place_box(model, (12.0, -3.0), "Truck", size_lw=(9.0, 2.5), yaw=4.0)
    ground_z = model.ground_z(np.array([[12.0, -3.0]]))[0]
    assert box.bottom_z == pytest.approx(ground_z) and box.size == (9.0, 2.5, SIZE_PRIORS["Truck"][2])
    assert box.yaw == pytest.approx(4.0 - 2 * np.pi)
    assert place_box(model, (5.0, 0.0), "Pedestrian").size == SIZE_PRIORS["Pedestrian"]
    with pytest.raises(ValueError, match="no size prior"):
        place_box(model, (5.0, 0.0), "Misc")
    with pytest.raises(ValueError, match="sides must be"):
        place_box(model, (5.0, 0.0), "Car", size_lw=(0.0, 1.0))
    # With the frame's index the box stands on the ground points around it, the road under it
    index = prepare_frame(points).index
    reach = max(1.0, 0.1 * np.hypot(12.0, -3.0))  # a tenth of the range, 1 m at least
    road = points[index.ground & (np.hypot(points[:, 0] - 12.0, points[:, 1] + 3.0) <= reach), 2]
    assert len(road) >= 10
    assert place_box(index, (12.0, -3.0), "Car").bottom_z == pytest.approx(float(np.median(road)), abs=1e-6)


def test_place_route_validates_and_answers_an_unsaved_manual_box(client, synthetic_root):
    r = client.post(f"{BASE}/place", json={"center": [10.0, 2.0], "size": [4.5, 1.9], "yaw": 0.5, "label": "Car"})
    assert r.status_code == 200, r.get_json()
    box = r.get_json()["box"]
    assert box["source"] == "manual" and box["label"] == "Car" and box["verified"] is False
    assert box["size"] == [4.5, 1.9, SIZE_PRIORS["Car"][2]] and box["center"][:2] == [10.0, 2.0]
    assert client.get(f"{BASE}/annotation").get_json()["revision"] == 0  # nothing saved
    bad = [{"center": [10.0], "label": "Car"}, {"center": [10.0, "x"], "label": "Car"},
           {"center": [10.0, 2.0], "label": "Tractor"}, {"center": [10.0, 2.0], "label": "Car", "size": [-1, 2]},
           {"center": [10.0, 2.0], "label": "Car", "size": [400, 2]}, {"center": [1e400, 2.0], "label": "Car"},
           {"center": [10.0, 2.0]}]
    for body in bad:
        r = client.post(f"{BASE}/place", json=body)
        assert r.status_code == 400, body
    r = client.post(f"{BASE}/place", data='{"center": [NaN, 1], "label": "Car"}', content_type="application/json")
    assert r.status_code == 400
    assert client.post(f"/api/frames/{SYN_SEQ}/nope/place", json={"center": [1, 2], "label": "Car"}).status_code == 404


def test_a_refused_click_offers_a_box_to_place(client, synthetic_root):
    points, objects, ids = _frame(synthetic_root)
    ground = np.frombuffer(client.get(f"{BASE}/ground").data, dtype=np.uint8).astype(bool)
    r = client.post(f"{BASE}/oneclick", json={"point": [0.0, 0.0, 40.0]})
    body = r.get_json()
    assert r.status_code == 422 and body["place"]["label"] == "Car" and body["place"]["center"][:2] == [0.0, 0.0]
    assert body["place_reason"] == "camera"  # the masks file holds an instance there
    wall = next(o for o in objects if o["label"] == "Wall" and o["size"][0] > 25)
    r = client.post(f"{BASE}/oneclick", json={"point": _point_of(points, ids, ground, wall)})
    body = r.get_json()
    assert r.status_code == 422 and "spans more than" in body["detail"]
    assert body["place"]["label"] == "Truck" and body["place"]["size"] == list(SIZE_PRIORS["Truck"])
    assert body["place_reason"] == "oversized"  # the page words it as the case the refusal is wrong


def test_an_oversized_cluster_is_flagged(synthetic_root):
    points, objects, ids = _frame(synthetic_root)
    frame = prepare_frame(points)
    index, ground = frame.index, frame.ground
    car = max((o for o in objects if o["label"] == "Car"), key=lambda o: np.count_nonzero(ids == o["id"]))
    click = np.asarray(_point_of(points, ids, ground, car))
    with pytest.raises(NoObjectError) as refused:
        one_click(prepare_frame(points, oneclick=OneClickConfig(max_points=20)).index, click)
    assert refused.value.oversized
    with pytest.raises(NoObjectError) as empty:
        one_click(index, np.array([0.0, 0.0, 40.0]))
    assert not empty.value.oversized


def test_a_second_click_on_a_boxed_object_names_the_box(client, synthetic_root):
    points, objects, ids = _frame(synthetic_root)
    ground = np.frombuffer(client.get(f"{BASE}/ground").data, dtype=np.uint8).astype(bool)
    cars = sorted((o for o in objects if o["label"] == "Car"), key=lambda o: -np.count_nonzero(ids == o["id"]))
    first = client.post(f"{BASE}/oneclick", json={"point": _point_of(points, ids, ground, cars[0])}).get_json()
    assert first["duplicate_of"] is None
    again = client.post(f"{BASE}/oneclick", json={"point": _point_of(points, ids, ground, cars[0]),
                                                  "boxes": [first["box"]]}).get_json()
    assert again["duplicate_of"] == first["box"]["id"] and again["box"] is None
    other = client.post(f"{BASE}/oneclick", json={"point": _point_of(points, ids, ground, cars[1]),
                                                  "boxes": [first["box"]]}).get_json()
    assert other["duplicate_of"] is None
    assert client.post(f"{BASE}/oneclick", json={"point": [1, 2, 3], "boxes": [{"id": "x"}]}).status_code == 400


def test_without_camera_masks_the_size_class_is_proposed(tmp_path):
    from app import create_app
    from latte.synthetic import make_sequence, write_raw_sequence

    drive = write_raw_sequence(make_sequence(seed=1, n_frames=1), tmp_path / "d")
    for f in (drive / "instances").glob("*.json"):
        f.unlink()
    client = create_app({"DATA_DIR": str(tmp_path / "d"), "ANNOTATIONS_DIR": str(tmp_path / "a")}).test_client()
    objects = json.loads((drive / "truth" / f"{FRAME}.json").read_text())["objects"]
    ids = np.load(drive / "truth" / f"{FRAME}_point_ids.npy")
    points = load_points(drive / "velodyne_points" / "data" / f"{FRAME}.bin")
    base = f"/api/frames/{drive.name}/{FRAME}"
    ground = np.frombuffer(client.get(f"{base}/ground").data, dtype=np.uint8).astype(bool)
    car = max((o for o in objects if o["label"] == "Car"), key=lambda o: np.count_nonzero(ids == o["id"]))
    body = client.post(f"{base}/oneclick", json={"point": _point_of(points, ids, ground, car)}).get_json()
    box = body["box"]
    assert body["shape_class"] == "Car" and box["label"] == "Car" and box["source"] == "oneclick"
    assert box["attributes"] == {"proposal": "size"} and box["verified"] is False
    assert bev_iou(Box3D(box["center"], box["size"], box["yaw"]), Box3D(car["center"], car["size"], car["yaw"])) > 0.7


def test_reference_labels_are_the_recordings_own(client, kitti_object, tmp_path):
    from app import create_app
    from latte.labels.kitti import read_label_file

    app = create_app({"DATA_DIR": str(kitti_object), "ANNOTATIONS_DIR": str(tmp_path / "a")})
    ref_client = app.test_client()
    boxes = ref_client.get("/api/frames/object-training/000001/reference").get_json()["boxes"]
    objects = [o for o in read_label_file(kitti_object / "label_2" / "000001.txt") if not o.is_dontcare]
    assert [b["label"] for b in boxes] == [o.type for o in objects]
    assert [b["id"] for b in boxes] == [f"000001-{k}" for k in range(len(objects))]
    points = load_points(kitti_object / "velodyne" / "000001.bin")
    for b in boxes:  # every KITTI box holds LiDAR points (the data README's check)
        assert Box3D(b["center"], b["size"], b["yaw"]).contains(points[:, :3]).any()
    assert client.get(f"{BASE}/reference").get_json() == {"boxes": []}  # raw drives have no label_2


def test_new_boxes_of_a_sequence_get_track_ids_of_their_own_when_saved(client, synthetic_root, tmp_path,
                                                                       kitti_object):
    points, objects, ids = _frame(synthetic_root)
    ground = np.frombuffer(client.get(f"{BASE}/ground").data, dtype=np.uint8).astype(bool)
    cars = sorted((o for o in objects if o["label"] == "Car"), key=lambda o: -np.count_nonzero(ids == o["id"]))
    made = [client.post(f"{BASE}/oneclick", json={"point": _point_of(points, ids, ground, c)}).get_json()["box"]
            for c in cars[:2]]
    made.append(client.post(f"{BASE}/place", json={"center": [9.0, 5.0], "label": "Van"}).get_json()["box"])
    assert [b["track_id"] for b in made] == [None] * 3  # offered: nobody kept them yet
    saved = client.put(f"{BASE}/annotation", json={"revision": 0, "boxes": made}).get_json()["boxes"]
    tracks = [b["track_id"] for b in saved]
    assert None not in tracks and len(set(tracks)) == 3
    from app import create_app

    frames = create_app({"DATA_DIR": str(kitti_object), "ANNOTATIONS_DIR": str(tmp_path / "a")}).test_client()
    box = frames.post("/api/frames/object-training/000001/place", json={"center": [9.0, 5.0], "label": "Car"})
    assert box.get_json()["box"]["track_id"] is None  # unrelated frames have no tracks


def _matches(boxes, truth, min_iou=0.5):
    """Pairs (proposal index, truth index) with BEV IoU >= min_iou, one to one (Hungarian)."""
    from scipy.optimize import linear_sum_assignment

    if not boxes or not truth:
        return []
    cost = -np.array([[bev_iou(b, t) for t in truth] for b in boxes])
    return [(i, j) for i, j in zip(*linear_sum_assignment(cost), strict=True) if -cost[i, j] >= min_iou]


def test_propose_proposes_every_object_and_saves_nothing(client, synthetic_root):
    points, objects, ids = _frame(synthetic_root)
    r = client.post(f"{BASE}/propose", json={})
    assert r.status_code == 200, r.get_json()
    body = r.get_json()
    assert body["camera"] is True  # the synthetic recording ships masks: they propose first
    boxes = body["boxes"]
    assert all(b["source"] == "auto" and not b["verified"] and 0 <= b["attributes"]["score"] <= 1 for b in boxes)
    assert all(b["track_id"] is None for b in boxes)  # offered, not kept yet: no track id spent on them
    truth = [o for o in objects if o["label"] in SIZE_PRIORS and np.count_nonzero(ids == o["id"]) >= 30]
    fitted = [Box3D(b["center"], b["size"], b["yaw"]) for b in boxes]
    pairs = _matches(fitted, [Box3D(o["center"], o["size"], o["yaw"]) for o in truth])
    assert len(pairs) >= 0.8 * len(truth)  # recall
    sure = [k for k, b in enumerate(boxes) if b["attributes"]["score"] >= 0.5]
    assert sum(1 for i, _ in pairs if i in sure) >= 0.7 * len(sure)  # precision of the sure ones
    assert all(boxes[i]["label"] == truth[j]["label"] for i, j in pairs)
    assert client.get(f"{BASE}/annotation").get_json()["revision"] == 0
    again = client.post(f"{BASE}/autolabel", json={"boxes": boxes}).get_json()["boxes"]  # the old name too
    assert again == []  # everything overlaps what the page has now
    assert client.post(f"{BASE}/autolabel", json={"boxes": "x"}).status_code == 400


def test_proposals_from_the_points_alone_skip_clutter(synthetic_root):
    from latte.synthetic import make_scene

    scene = make_scene(3)
    frame = prepare_frame(scene.points)
    proposals = propose(frame.index)
    truth = [o for o in scene.objects if o.is_object and np.count_nonzero(scene.point_ids == o.id) >= 30]
    pairs = _matches([p.box for p in proposals], [o.box for o in truth])
    assert len(pairs) == len(truth) == len(proposals)  # every object, and no wall or pole
    assert all(p.source == "shape" for p in proposals)


def _scan_lines(range_at, jitter=0.0, seed=0):
    """Points of a 64-beam scan (0.18 degrees apart in azimuth, 0.42 in elevation) on the surface
    ``range_at(azimuth, elevation)`` (rad -> m), with 1.5 cm of range noise and ``jitter`` m more
    (uniform, deeper only: leaves behind leaves)."""
    rng = np.random.default_rng(seed)
    az, el = np.meshgrid(np.radians(np.arange(-5.0, 5.0, 0.18)), np.radians(np.arange(-4.0, 0.0, 0.42)))
    az, el = az.ravel(), el.ravel()
    r = range_at(az, el) + rng.normal(0.0, 0.015, az.shape) + rng.uniform(0.0, jitter, az.shape)
    return np.column_stack([r * np.cos(el) * np.cos(az), r * np.cos(el) * np.sin(az), r * np.sin(el)])


def test_a_surface_as_rough_along_the_scan_lines_as_a_hedge_scores_low():
    """A car's panel is smooth along each beam's scan line (its range jumps by the noise alone);
    a hedge's leaves scatter the range by tens of centimetres from one point to the next."""
    from latte.proposals import ProposalConfig
    from latte.proposals.scoring import smoothness

    config = ProposalConfig()
    panel = _scan_lines(lambda az, el: 20.0 / np.cos(az - 0.3))  # a plane 20 m off, seen obliquely
    assert smoothness(panel, config) == 1.0
    hedge = _scan_lines(lambda az, el: 20.0 / np.cos(az - 0.3), jitter=0.35)
    assert smoothness(hedge, config) <= 0.2
    assert smoothness(hedge[:4], config) == 1.0  # a handful of points tells nothing


def test_real_hedges_are_not_proposed_as_sure_vehicles(kitti_object):
    """Object frames 000003 and 000004 (no masks files): the hedges beside the road are as big as
    cars and stand clear, but their leaves are rough along the scan lines; the only sure
    proposal left in the camera's view there is the labelled car (the sign board on two posts in
    000004, 2.25 m tall, was a sure cyclist until people's heights counted)."""
    from latte.dataset import Dataset, load_calibration, load_image
    from latte.labels.kitti import object_to_box, read_label_file

    seq = next(iter(Dataset.discover(kitti_object).sequences.values()))
    unlabelled = {}
    for frame_id in ("000003", "000004"):
        ref = seq.frame(frame_id)
        calib = load_calibration(ref)
        labels = [object_to_box(o, calib) for o in read_label_file(ref.label) if not o.is_dontcare]
        height, width = load_image(ref.image).shape[:2]
        sure = []
        for p in propose(prepare_frame(load_points(ref.velodyne)).index):
            uv, depth = calib.project_velo(np.array([p.box.center]))
            in_view = depth[0] > 0 and 0 <= uv[0, 0] < width and 0 <= uv[0, 1] < height
            if p.score >= 0.5 and in_view and np.hypot(*p.box.center[:2]) <= 50:
                sure.append(p)
        unlabelled[frame_id] = [p.label for p in sure if max(bev_iou(p.box, b) for b in labels) < 0.5]
        if frame_id == "000003":
            assert any(p.label == "Car" and bev_iou(p.box, labels[0]) >= 0.7 for p in sure)
    assert unlabelled == {"000003": [], "000004": []}, unlabelled


def test_prelabel_boxes_proposes_where_nobody_saved_and_resumes(synthetic_root, tmp_path, capsys):
    from latte.annotation import BoxAnnotation
    from latte.cli import main
    from latte.dataset import Dataset
    from latte.prelabel import propose_sequence
    from latte.store import AnnotationStore

    store = AnnotationStore(tmp_path / "ann")
    mine = BoxAnnotation("mine", Box3D((9, 0, -1), (4, 2, 1.5), 0), "Car")
    store.save(SYN_SEQ, "0000000001", 0, [mine])  # someone's work
    dataset = Dataset.discover(synthetic_root)

    def stop(frame_id):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):  # stopped after the first frame: that one is saved
        propose_sequence(dataset, store, SYN_SEQ, progress=False, on_frame=stop)
    first = store.load(SYN_SEQ, "0000000000")
    assert first.revision == 1 and first.boxes and {b.source for b in first.boxes} == {"auto"}
    assert main(["prelabel", "--data", str(synthetic_root), "--annotations", str(tmp_path / "ann"), "--boxes"]) == 0
    out = capsys.readouterr().out
    assert "in 1 frame(s) (1 with camera masks), 2 with saved work left alone" in out
    assert store.load(SYN_SEQ, "0000000000").revision == 1  # done before: not proposed again
    assert store.load(SYN_SEQ, "0000000001").boxes == (mine,)  # saved work untouched
    last = store.load(SYN_SEQ, "0000000002")
    assert last.revision == 1 and all(not b.verified and b.track_id is not None for b in last.boxes)
    points, objects, ids = _frame(synthetic_root)
    truth = [Box3D(o["center"], o["size"], o["yaw"]) for o in objects
             if o["label"] in SIZE_PRIORS and np.count_nonzero(ids == o["id"]) >= 30]
    assert len(_matches([b.box for b in first.boxes], truth)) >= 0.8 * len(truth)  # the masks took part


def _exact_mask_fusion(scene):
    """A synthetic scene's frame, its fusion with the scene's exact masks as camera instances, and
    the objects in the instances' order."""
    from latte.frame import prepare_frame
    from latte.fusion.frame_fusion import FrameFusion
    from latte.segmentation.base import Instance
    from latte.synthetic import DETECTOR_WORDS

    frame = prepare_frame(scene.points)
    order = [o for o in scene.objects if o.id in scene.masks]
    instances = [Instance(scene.masks[o.id], DETECTOR_WORDS[o.label], 1.0, (0.0, 0.0, 1.0, 1.0)) for o in order]
    fusion = FrameFusion.compute(scene.points, frame.ground, scene.image, scene.calibration, instances, "masks")
    return frame, fusion, order


def test_a_camera_instance_merged_with_the_wall_behind_it_is_repaired_to_its_class_size():
    """A car parked 0.75 m in front of a wall (sequence seed 5): the wall's points come through the
    mask's edges (a few are enough: the wall's points the camera does not see join the instance's),
    and the instance's box ran 24 m along the wall.
    One-click on the instance's points repairs it to the car."""
    from latte.geometry import bev_iou
    from latte.proposals import propose
    from latte.synthetic import make_sequence

    scene = make_sequence(seed=5, n_frames=1)[0]
    car = next(o for o in scene.objects if o.id == 0)
    wall = next(o for o in scene.objects if o.label == "Wall")
    assert car.label == "Car" and abs(car.box.center[1] - wall.box.center[1]) < 2.0
    frame, fusion, order = _exact_mask_fusion(scene)
    mine = order.index(car)
    assert np.count_nonzero(np.asarray(fusion.ids)[scene.point_ids == wall.id] == mine) > 0  # the wall came through
    proposals = propose(frame.index, fusion)
    assert all(p.box.size[0] < 18.0 for p in proposals)
    best = max(proposals, key=lambda p: bev_iou(p.box, car.box))
    assert best.label == "Car" and best.source == "masks" and bev_iou(best.box, car.box) >= 0.7


def test_a_camera_car_merged_with_the_car_parked_behind_it_gets_a_car_s_box():
    """Sequence seed 2: a car 5 m in front of another in the same lane, the one behind partly
    hidden; the car's instance took the points of both and its box was 6.3 m long, 1 m off.  A
    car or van box longer than its prior by one-click's merge margin is repaired as a click is."""
    from latte.geometry import bev_iou
    from latte.proposals import propose
    from latte.synthetic import make_sequence

    scene = make_sequence(seed=2, n_frames=1)[0]
    car = next(o for o in scene.objects if o.id == 1)
    behind = [o for o in scene.objects if o.id != 1 and o.label == "Car"
              and np.hypot(*np.subtract(o.box.center[:2], car.box.center[:2])) < 6]
    assert car.label == "Car" and behind
    frame, fusion, _ = _exact_mask_fusion(scene)
    best = max(propose(frame.index, fusion), key=lambda p: bev_iou(p.box, car.box))
    assert best.label == "Car" and best.box.size[0] < 4.8 and bev_iou(best.box, car.box) >= 0.8


def test_a_camera_truck_that_took_points_of_the_car_behind_it_gets_a_truck_s_width():
    """Sequence seed 6, frame 6: a car comes out from behind a truck, a metre past the truck's far
    end as the sensor sees it; the truck's instance took five of the car's points and its box was
    7.6 m wide.
    A vehicle box wider than its prior by one-click's merge margin is repaired as a click is."""
    from latte.geometry import bev_iou
    from latte.proposals import propose
    from latte.synthetic import make_sequence

    scene = make_sequence(seed=6, n_frames=7)[6]
    truck = next(o for o in scene.objects if o.label == "Truck")
    frame, fusion, order = _exact_mask_fusion(scene)
    best = max(propose(frame.index, fusion), key=lambda p: bev_iou(p.box, truck.box))
    assert best.label == "Truck" and best.source == "masks"
    assert best.box.size[1] < 3.0 and bev_iou(best.box, truck.box) >= 0.8, best.box
