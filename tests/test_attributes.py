"""A box's attributes: occlusion from the scan's rays, truncation from the camera, the annotator's
values over both, the class configuration's free flags; checked on save and carried by every export."""

from __future__ import annotations

import json
import math
from collections import Counter

import numpy as np
import pytest

from latte.annotation import BoxAnnotation, ValidationError
from latte.dataset import Dataset, load_calibration, load_points
from latte.evaluation import split_of
from latte.exchange import export_sequence, import_sequence
from latte.frame import prepare_frame
from latte.geometry import Box3D
from latte.labels.kitti import object_to_box, parse_label_line, read_label_file
from latte.occlusion import RayImage
from latte.settings import Settings, SettingsError
from latte.store import AnnotationStore

CAR = Box3D((20.0, 0.0, -0.9), (4.0, 1.8, 1.6), 0.0)


STEP = math.radians(0.1)


def _scan(*walls, step=STEP):
    """Points where rays from the origin (every ``step`` in azimuth and elevation) first meet the walls
    (x = distance, y from..to, z from..to) and the box CAR's near face."""
    az, el = np.meshgrid(np.arange(-0.3, 0.3, step), np.arange(-0.15, 0.1, step))
    d = np.column_stack([np.cos(el.ravel()) * np.cos(az.ravel()), np.cos(el.ravel()) * np.sin(az.ravel()),
                         np.sin(el.ravel())])
    best = np.full(len(d), np.inf)
    near_face = CAR.center[0] - CAR.size[0] / 2
    for x, (y0, y1), (z0, z1) in [*walls, (near_face, (-0.9, 0.9), (-1.7, -0.1))]:
        t = x / d[:, 0]
        y, z = d[:, 1] * t, d[:, 2] * t
        best = np.where((y >= y0) & (y <= y1) & (z >= z0) & (z <= z1) & (t < best), t, best)
    hit = np.isfinite(best)
    return np.column_stack([d[hit] * best[hit, None], np.ones(hit.sum())]).astype(np.float32)


def test_a_box_in_the_open_is_visible_and_one_behind_a_wall_is_largely_occluded():
    assert RayImage(_scan()).occlusion(CAR).level == 0
    half = RayImage(_scan((12.0, (-0.5, 0.0), (-2.0, 1.0)))).occlusion(CAR)  # hides about a quarter of it
    assert half.level == 1 and 0.1 < half.share < 0.5
    hidden = RayImage(_scan((12.0, (-0.8, 0.8), (-2.0, 1.0)))).occlusion(CAR)
    assert hidden.level == 2 and hidden.share > 0.8
    assert RayImage(_scan()).occlusion(Box3D((-20.0, 0.0, -0.9), (4.0, 1.8, 1.6), 0.0)).level == 3  # no rays there


def test_computed_levels_agree_with_kittis_annotators_on_the_tuning_frames(kitti_data):
    """The thresholds were set before these frames were looked at; the report part is the bench's
    (bench/occlusion_real.py)."""
    counts = Counter()
    for ref in Dataset.discover(kitti_data).sequence("object-training").frames:
        if split_of("object-training", ref.frame_id) != "tuning":
            continue
        frame = prepare_frame(load_points(ref.velodyne))
        rays, calib = RayImage(frame.points, frame.ground), load_calibration(ref)
        for obj in read_label_file(ref.label):
            if obj.type != "DontCare":
                counts[abs(rays.occlusion(object_to_box(obj, calib)).level - obj.occluded)] += 1
    total = sum(counts.values())
    assert total >= 15 and counts[0] / total >= 0.8 and (counts[0] + counts[1]) / total >= 0.9


def test_attributes_are_checked_on_save_naming_the_field():
    base = {"id": "a", "center": [1, 2, 0], "size": [4, 2, 1.5], "yaw": 0}
    ok = BoxAnnotation.from_json({**base, "attributes": {"occluded": 2, "truncated": 0.25, "flags": ["parked"]}})
    assert ok.attributes["occluded"] == 2
    for attributes, field in (({"occluded": 4}, "occluded"), ({"occluded": True}, "occluded"),
                              ({"truncated": 1.5}, "truncated"), ({"truncated": "0.2"}, "truncated"),
                              ({"flags": "parked"}, "flags"), ({"flags": ["a", "a"]}, "flags"),
                              ({"flags": ["x" * 41]}, "flags")):
        with pytest.raises(ValidationError, match=f"attributes.{field}"):
            BoxAnnotation.from_json({**base, "attributes": attributes})


def test_the_class_configuration_names_each_classs_flags(tmp_path):
    assert "parked" in Settings().labels.attributes["Car"]
    path = tmp_path / "latte.toml"
    path.write_text('[classes]\nattributes = { Car = ["parked", "towing"], Bus = ["articulated"] }\n')
    settings = Settings().with_file(path)
    assert settings.labels.attributes["Car"] == ("parked", "towing") and settings.labels.attributes["Bus"] == (
        "articulated",)
    assert "Pedestrian" in settings.labels.attributes  # the others as they were
    assert settings.public()["classes"]["attributes"]["Car"] == ["parked", "towing"]
    for bad in ('{ Car = "parked" }', '{ Car = ["a,b"] }', '{ Car = [1] }'):
        path.write_text(f"[classes]\nattributes = {bad}\n")
        with pytest.raises(SettingsError, match="classes.attributes.Car"):
            Settings().with_file(path)


def _synthetic_store(synthetic_root, tmp_path):
    dataset = Dataset.discover(synthetic_root)
    [seq] = dataset.sequences.values()
    return dataset, seq, AnnotationStore(tmp_path / "a")


def test_the_kitti_export_writes_the_annotators_values_else_computed_ones(synthetic_root, tmp_path):
    dataset, seq, store = _synthetic_store(synthetic_root, tmp_path)
    ref = seq.frames[0]
    truth = json.loads((ref.velodyne.parents[2] / "truth" / f"{ref.frame_id}.json").read_text())["objects"]
    cars = [Box3D(o["center"], o["size"], o["yaw"]) for o in truth if o["label"] == "Car"]
    cars = [b for b in cars if b.center[0] > 5][:2]
    store.save(seq.id, ref.frame_id, 0, [
        BoxAnnotation("set", cars[0], "Car", attributes={"occluded": 2, "truncated": 0.3, "flags": ["parked"]}),
        BoxAnnotation("auto", cars[1], "Car")])
    lines = export_sequence(dataset, store, seq.id, "kitti").files[f"label_2/{ref.frame_id}.txt"].decode().splitlines()
    by_place = {round(o.location[2]): o for o in map(parse_label_line, lines)}  # rect z: distance ahead
    calib = load_calibration(ref)
    mine = by_place[round(calib.velo_to_rect(np.array([cars[0].center]))[0, 2])]
    assert mine.occluded == 2 and mine.truncated == pytest.approx(0.3)
    frame = prepare_frame(load_points(ref.velodyne))
    other = by_place[round(calib.velo_to_rect(np.array([cars[1].center]))[0, 2])]
    assert other.occluded == RayImage(frame.points, frame.ground).occlusion(cars[1]).level


def test_sustechpoints_carries_the_flags_as_obj_attr_and_back(tmp_path):
    from camera_scenes import sustech_cameras

    from latte.synthetic import make_scene

    sustech_cameras(tmp_path / "d", [make_scene(seed=5)])
    dataset = Dataset.discover(tmp_path / "d")
    store = AnnotationStore(tmp_path / "a")
    box = BoxAnnotation("x", CAR, "Car", attributes={"flags": ["parked", "door open"], "occluded": 1})
    store.save("scene-cams", "000000", 0, [box])
    [obj] = json.loads(export_sequence(dataset, store, "scene-cams", "sustechpoints").files["label/000000.json"])
    assert obj["obj_attr"] == "parked, door open" and obj["occluded"] == 1 and "truncated" not in obj
    (tmp_path / "d" / "scene-cams" / "label" / "000000.json").write_text(json.dumps([obj]))
    import_sequence(dataset, store, "scene-cams", "sustechpoints", force=True)
    [back] = store.load("scene-cams", "000000").boxes
    assert back.attributes["flags"] == ["parked", "door open"] and back.attributes["occluded"] == 1


def test_the_visibility_route_says_what_the_export_would_compute(client, synthetic_root):
    from synthetic_data import SYN_SEQ

    frame = "0000000000"
    ahead = {"id": "b", "center": [12.0, 0.0, -0.9], "size": [4, 1.8, 1.5], "yaw": 0}
    body = client.post(f"/api/frames/{SYN_SEQ}/{frame}/visibility", json={"box": ahead}).get_json()
    assert body["occluded"] in (0, 1, 2, 3) and body["truncated"] == pytest.approx(0.0)
    aside = {"id": "b", "center": [3.0, 4.0, -0.9], "size": [4, 1.8, 1.5], "yaw": 0}
    beside = client.post(f"/api/frames/{SYN_SEQ}/{frame}/visibility", json={"box": aside}).get_json()
    assert beside["truncated"] is not None and beside["truncated"] > 0.3  # half of it beside the image
    classes = client.get("/api/classes").get_json()
    assert "parked" in classes["attributes"]["Car"] and classes["occlusion_levels"]["2"] == "largely occluded"
    assert client.post(f"/api/frames/{SYN_SEQ}/{frame}/visibility", json={}).status_code == 400
