import json

import numpy as np

from latte.cli import make_demo_data
from latte.dataset import Dataset, load_calibration, load_points
from latte.geometry import Box3D
from latte.labels.kitti import object_to_box, read_label_file
from latte.synthetic import make_scene, make_sequence


def test_scenes_are_deterministic():
    a, b = make_scene(4), make_scene(4)
    assert np.array_equal(a.points, b.points) and np.array_equal(a.image, b.image)
    assert not np.array_equal(make_scene(5).points, a.points)


def test_points_hit_what_they_say():
    scene = make_scene(0)
    assert 80_000 < len(scene.points) < 130_000
    for obj in scene.objects:
        mine = scene.points[scene.point_ids == obj.id, :3]
        if len(mine):
            assert obj.box.contains(mine, margin=0.1).mean() > 0.99
    ground = scene.points[scene.ground_truth]
    z = scene.ground.z(ground[:, 0].astype(float), ground[:, 1].astype(float))
    assert np.abs(ground[:, 2] - z).max() < 0.15


def test_masks_match_projected_points():
    scene = make_scene(3)
    calib = scene.calibration
    assert scene.masks
    for obj_id, mask in scene.masks.items():
        pts = scene.points[scene.point_ids == obj_id, :3]
        uv, depth = calib.project_velo(pts)
        ok = calib.in_image(uv, depth, mask.shape[1], mask.shape[0])
        px = np.floor(uv[ok]).astype(int)
        if ok.sum() > 20:
            assert mask[px[:, 1], px[:, 0]].mean() > 0.8


def test_a_car_in_front_of_a_long_wall_has_its_mask():
    """The camera draws what is nearest at each pixel: a 30 m wall whose centre is nearer than a car
    parked 0.75 m in front of it does not cover the car (a painter's order by centre did: its mask
    held 1 of its 345 points and the camera proposed nothing there)."""
    from latte.synthetic import GroundShape, SceneObject, on_ground, render_scene

    ground = GroundShape()
    made = [SceneObject(0, "Car", on_ground(ground, "Car", 17.0, -10.25, 3.14, (4.2, 1.75, 1.5)), track_id=0),
            SceneObject(1, "Wall", on_ground(ground, "Wall", 10.0, -12.0, 0.0, (30.0, 0.3, 2.5)))]
    scene = render_scene(made, np.random.default_rng(7), ground=ground)
    calib = scene.calibration
    pts = scene.points[scene.point_ids == 0, :3]
    uv, depth = calib.project_velo(pts)
    ok = calib.in_image(uv, depth, scene.image.shape[1], scene.image.shape[0])
    px = np.floor(uv[ok]).astype(int)
    assert ok.sum() > 200 and scene.masks[0][px[:, 1], px[:, 0]].mean() > 0.9


def test_sequences_move_objects():
    scenes = make_sequence(seed=2, n_frames=3)
    first = {o.id: o.box for o in scenes[0].objects if o.is_object}
    last = {o.id: o.box for o in scenes[2].objects if o.is_object}
    moved = [np.hypot(last[i].center[0] - b.center[0], last[i].center[1] - b.center[1]) for i, b in first.items()]
    assert min(moved) > 0.2  # every object moves at 10 Hz; pedestrians 1.4 m/s


def test_written_recording_reads_back(tmp_path):
    make_demo_data(tmp_path / "demo", frames=2)
    dataset = Dataset.discover(tmp_path / "demo")
    [seq] = dataset.sequences.values()
    ref = seq.frames[0]
    calib = load_calibration(ref)
    points = load_points(ref.velodyne)
    truth = json.loads((seq.root / "truth" / f"{ref.frame_id}.json").read_text())["objects"]
    labels = read_label_file(seq.root / "label_2" / f"{ref.frame_id}.txt")
    objects = [o for o in truth if o["label"] in ("Car", "Van", "Truck", "Pedestrian", "Cyclist")]
    assert len(labels) == len(objects)
    for label, obj in zip(labels, objects, strict=True):
        box = object_to_box(label, calib)
        assert np.allclose(box.center, obj["center"], atol=0.01)
    coco = json.loads((seq.root / "instances" / f"{ref.frame_id}.json").read_text())
    assert coco["annotations"] and {c["name"] for c in coco["categories"]} <= {"car", "truck", "person", "bicycle"}
    assert len(points) > 50_000
    assert Box3D(objects[0]["center"], objects[0]["size"], objects[0]["yaw"]).contains(points).any()
    assert make_demo_data(tmp_path / "demo", frames=2) == tmp_path / "demo"  # a second call reuses it


def test_nothing_drives_through_the_wall_or_another_object():
    """Sequences' paths: no two boxes (the wall's included) overlap in any frame; a mover that would
    cross one waits where it is (seed 1's car 0 heads into the wall at 8 m/s)."""
    from latte.geometry import bev_iou
    from latte.synthetic import sequence_layout

    for seed in range(10):
        _, _, frames = sequence_layout(seed, n_frames=10)
        for placed in frames:
            assert all(bev_iou(a.box, b.box) == 0 for i, a in enumerate(placed) for b in placed[i + 1:]), seed
    _, _, frames = sequence_layout(1, n_frames=10)
    first, last = ({o.id: o.box.center for o in f} for f in (frames[0], frames[-1]))
    assert first[0] == last[0]  # it waits
    assert sum(first[k] != last[k] for k in first) >= 5  # the others move


def test_one_object_more_leaves_the_others_points_alone():
    """Every ray draws its noise whatever it hits: adding an object changes no other object's points
    (where it does not hide them), nor the next frame's noise."""
    from latte.synthetic import GroundShape, SceneObject, on_ground, render_scene

    ground = GroundShape()
    car = SceneObject(0, "Car", on_ground(ground, "Car", 12.0, -4.0, 0.3), track_id=0)
    extra = SceneObject(1, "Van", on_ground(ground, "Van", -15.0, 8.0, 1.0), track_id=1)
    rng_a, rng_b = np.random.default_rng(3), np.random.default_rng(3)
    alone, both = render_scene([car], rng_a, ground=ground), render_scene([car, extra], rng_b, ground=ground)
    assert np.array_equal(alone.points[alone.point_ids == 0], both.points[both.point_ids == 0])
    assert (both.point_ids == 1).sum() > 100
    assert np.array_equal(rng_a.random(5), rng_b.random(5))
