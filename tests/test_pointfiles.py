"""PCD and PLY recordings: the files real recorders write, a folder of scans as a sequence, and a
SUSTechPOINTS scene (camera, calibration, labels) moved over and back."""

from __future__ import annotations

import json
import math
import struct

import numpy as np
import pytest
from PIL import Image
from plyfile import PlyData, PlyElement
from pypcd4 import Encoding, PointCloud

from latte.annotation import BoxAnnotation
from latte.dataset import Dataset, DatasetError, load_calibration, load_points
from latte.exchange import export_sequence, import_sequence
from latte.frame import prepare_frame
from latte.geometry import Box3D, bev_iou
from latte.labels.classes import keyword_label
from latte.oneclick import one_click
from latte.store import AnnotationStore
from latte.synthetic import LidarConfig, make_scene

POINTS = np.array([[1.0, 2.0, -1.5, 0.25], [3.5, -4.0, 0.5, 1.0], [10.0, 0.0, -1.7, 0.0]], dtype=np.float32)


@pytest.mark.parametrize("encoding", [Encoding.ASCII, Encoding.BINARY, Encoding.BINARY_COMPRESSED])
def test_pcd_of_every_encoding_reads_as_the_points(tmp_path, encoding):
    path = tmp_path / "scan.pcd"
    PointCloud.from_xyzi_points(POINTS).save(path, encoding=encoding)
    assert np.allclose(load_points(path), POINTS, atol=1e-6)


def _pcl_padded(path, points, zero_count: bool):
    """A binary PCD as PCL writes it: padding fields named _ (one with COUNT 0), 8-bit intensity."""
    count = "0" if zero_count else "4"
    header = ("# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z _ intensity _\n"
              f"SIZE 4 4 4 1 1 1\nTYPE F F F U U U\nCOUNT 1 1 1 {count} 1 3\nWIDTH {len(points)}\nHEIGHT 1\n"
              f"VIEWPOINT 0 0 0 1 0 0 0\nPOINTS {len(points)}\nDATA binary\n")
    pad = b"" if zero_count else b"\0" * 4
    rows = b"".join(struct.pack("<fff", *p[:3]) + pad + struct.pack("<B", int(round(p[3] * 255))) + b"\0" * 3
                    for p in points)
    path.write_bytes(header.encode() + rows)


@pytest.mark.parametrize("zero_count", [False, True])
def test_pcl_padding_fields_and_8_bit_intensity(tmp_path, zero_count):
    path = tmp_path / "pcl.pcd"
    _pcl_padded(path, POINTS, zero_count)
    points = load_points(path)
    assert np.allclose(points[:, :3], POINTS[:, :3]) and np.allclose(points[:, 3], POINTS[:, 3], atol=1 / 255)


def test_missing_intensity_other_names_and_nan_returns(tmp_path):
    xyz = np.vstack([POINTS[:, :3], [[np.nan, np.nan, np.nan]]]).astype(np.float32)  # an organised cloud's gap
    PointCloud.from_xyz_points(xyz).save(tmp_path / "a.pcd", encoding=Encoding.BINARY)
    points = load_points(tmp_path / "a.pcd")
    assert len(points) == 3 and np.all(points[:, 3] == 0)
    vertex = np.array([tuple(p) for p in POINTS], dtype=[("x", "f4"), ("y", "f4"), ("z", "f4"), ("reflectivity", "u2")])
    vertex["reflectivity"] = [100, 2000, 0]
    PlyData([PlyElement.describe(vertex, "vertex")], text=False).write(str(tmp_path / "b.ply"))
    points = load_points(tmp_path / "b.ply")
    assert np.allclose(points[:, :3], POINTS[:, :3]) and np.allclose(points[:, 3], [0.05, 1.0, 0.0])


def test_ply_ascii_and_binary(tmp_path):
    vertex = np.array([tuple(p) for p in POINTS], dtype=[("x", "f4"), ("y", "f4"), ("z", "f4"), ("intensity", "f4")])
    for text in (True, False):
        PlyData([PlyElement.describe(vertex, "vertex")], text=text).write(str(tmp_path / f"{text}.ply"))
        assert np.allclose(load_points(tmp_path / f"{text}.ply"), POINTS)


@pytest.mark.parametrize("content, needle", [(b"# .PCD v0.7\nVERSION 0.7\nFIELDS x y\n", "not a readable PCD"),
                                             (b"ply\nformat ascii 1.0\nend_header\n", "not a readable PLY")])
def test_malformed_files_say_which_and_why(tmp_path, content, needle):
    path = tmp_path / ("bad.pcd" if content.startswith(b"#") else "bad.ply")
    path.write_bytes(content)
    with pytest.raises(DatasetError, match=needle):
        load_points(path)


def test_a_truncated_binary_pcd_is_refused(tmp_path):
    PointCloud.from_xyzi_points(POINTS).save(tmp_path / "t.pcd", encoding=Encoding.BINARY)
    raw = (tmp_path / "t.pcd").read_bytes()
    (tmp_path / "t.pcd").write_bytes(raw[:-7])
    with pytest.raises(DatasetError, match="t.pcd"):
        load_points(tmp_path / "t.pcd")


def _write_pcd(path, points):
    PointCloud.from_xyzi_points(points.astype(np.float32)).save(path, encoding=Encoding.BINARY_COMPRESSED)


def test_a_folder_of_scans_from_a_higher_mount_is_a_sequence_and_one_click_works(tmp_path):
    """A sensor 2.5 m up (not KITTI's 1.73 m): ground removal and one-click find the car all the same."""
    scenes = [make_scene(seed=s, lidar=LidarConfig(sensor_height=2.5)) for s in (3, 4)]
    folder = tmp_path / "drive"
    folder.mkdir()
    for k, scene in enumerate(scenes):
        _write_pcd(folder / f"{k:06d}.pcd", scene.points)
    dataset = Dataset.discover(tmp_path)
    [seq] = dataset.sequences.values()
    assert seq.layout == "point_files" and seq.is_sequence and seq.frame_ids == ["000000", "000001"]
    assert not seq.has_images and not seq.has_calibration
    scene = scenes[0]
    points = load_points(seq.frames[0].velodyne)
    assert len(points) == len(scene.points)
    index = prepare_frame(points).index
    cars = [o for o in scene.objects if o.label == "Car"]
    car = max(cars, key=lambda o: np.count_nonzero(scene.point_ids == o.id))
    mine = scene.points[scene.point_ids == car.id, :3]
    click = mine[np.argmin(np.linalg.norm(mine - np.asarray(car.box.center), axis=1))]
    box = one_click(index, click, label="Car").box
    assert bev_iou(box, car.box) > 0.7
    assert abs(box.bottom_z - car.box.bottom_z) < 0.25  # on the ground 2.5 m below the sensor


def _sustech_scene(root, scenes):
    scene_dir = root / "scene-01"
    for sub in ("lidar", "camera/front", "calib/camera", "label"):
        (scene_dir / sub).mkdir(parents=True)
    calib = scenes[0].calibration
    K = calib.P2[:, :3]
    extrinsic = calib.T_rect_velo.copy()
    extrinsic[:3, 3] += np.linalg.solve(K, calib.P2[:, 3])  # KITTI's P2 holds camera 2's offset from camera 0
    (scene_dir / "calib" / "camera" / "front.json").write_text(json.dumps({
        "extrinsic": extrinsic.reshape(-1).tolist(), "intrinsic": K.reshape(-1).tolist()}))
    labels = []
    for k, scene in enumerate(scenes):
        _write_pcd(scene_dir / "lidar" / f"{k:06d}.pcd", scene.points)
        Image.fromarray(scene.image).save(scene_dir / "camera" / "front" / f"{k:06d}.jpg")
        objects = [{"obj_type": "Bus" if o.label == "Truck" else o.label, "obj_id": str(o.id),
                    "psr": {"position": dict(zip("xyz", o.box.center, strict=True)),
                            "rotation": {"x": 0.01, "y": -0.02, "z": o.box.yaw},
                            "scale": dict(zip("xyz", o.box.size, strict=True))}}
                   for o in scene.objects if o.is_object]
        (scene_dir / "label" / f"{k:06d}.json").write_text(json.dumps(objects if k == 0 else {"objs": objects}))
        labels.append(objects)
    return scene_dir, labels


def test_a_sustechpoints_scene_moves_over_and_back(tmp_path):
    scenes = [make_scene(seed=s) for s in (5, 6)]
    scene_dir, labels = _sustech_scene(tmp_path / "data", scenes)
    dataset = Dataset.discover(tmp_path / "data")
    [seq] = dataset.sequences.values()
    assert seq.layout == "sustechpoints" and seq.has_images and seq.has_calibration
    ref = seq.frames[0]
    calib = load_calibration(ref)
    car = next(o for o in scenes[0].objects if o.label == "Car")
    pixels, _ = scenes[0].calibration.project_rect(scenes[0].calibration.velo_to_rect(np.array([car.box.center])))
    ours, _ = calib.project_rect(calib.velo_to_rect(np.array([car.box.center])))
    assert np.allclose(ours, pixels, atol=1.0)  # the camera sees the car where the scene drew it
    store = AnnotationStore(tmp_path / "ann")
    result = import_sequence(dataset, store, seq.id, "sustechpoints")
    assert result.imported == seq.frame_ids
    boxes = store.load(seq.id, ref.frame_id).boxes
    truth = {str(o.id): o for o in scenes[0].objects if o.is_object}
    assert len(boxes) == len(truth)
    for b in boxes:
        o = truth[str(b.track_id)]
        assert math.dist(b.box.center, o.box.center) < 1e-6 and bev_iou(b.box, o.box) > 0.999
        assert b.label == (keyword_label("bus") if o.label == "Truck" else o.label)  # by the keyword table
    # edit one box, export, and compare with what came in
    first = boxes[0]
    moved = BoxAnnotation(first.id, Box3D((first.box.center[0] + 1, *first.box.center[1:]), first.box.size,
                                          first.box.yaw), first.label, first.track_id, "manual", True,
                          first.attributes)
    store.save(seq.id, ref.frame_id, 1, [moved, *boxes[1:]])
    files = export_sequence(dataset, store, seq.id, "sustechpoints").files
    assert sorted(files) == [f"label/{f}.json" for f in seq.frame_ids]
    for k, frame in enumerate(seq.frame_ids):
        out = json.loads(files[f"label/{frame}.json"])
        assert len(out) == len(labels[k])
        for got, want in zip(out, labels[k], strict=True):
            assert got["obj_type"] == want["obj_type"] and got["obj_id"] == want["obj_id"]  # "Bus" kept
            assert got["psr"]["rotation"] == pytest.approx(want["psr"]["rotation"])  # roll and pitch kept
            assert got["psr"]["scale"] == pytest.approx(want["psr"]["scale"])
            shift = 1.0 if (k, got["obj_id"]) == (0, want["obj_id"]) and got is out[0] else 0.0
            assert got["psr"]["position"]["x"] == pytest.approx(want["psr"]["position"]["x"] + shift)


def test_a_malformed_sustechpoints_label_is_refused_and_nothing_is_written(tmp_path):
    scene_dir, _ = _sustech_scene(tmp_path / "data", [make_scene(seed=5)])
    (scene_dir / "label" / "000000.json").write_text(json.dumps([{"obj_type": "Car", "psr": {
        "position": {"x": 1, "y": 2, "z": 0}, "scale": {"x": -1, "y": 2, "z": 1}}}]))
    dataset = Dataset.discover(tmp_path / "data")
    [seq] = dataset.sequences.values()
    store = AnnotationStore(tmp_path / "ann")
    from latte.exchange import ExchangeError

    with pytest.raises(ExchangeError, match="object 0: scale must be positive"):
        import_sequence(dataset, store, seq.id, "sustechpoints")
    assert store.load(seq.id, "000000").revision == 0


def test_the_server_serves_a_folder_of_scans_without_a_camera(tmp_path):
    from app import create_app

    scene = make_scene(seed=3)
    folder = tmp_path / "data" / "pcd-drive"
    folder.mkdir(parents=True)
    for k in range(2):
        _write_pcd(folder / f"{k:06d}.pcd", scene.points)
    client = create_app({"DATA_DIR": str(tmp_path / "data"), "ANNOTATIONS_DIR": str(tmp_path / "ann"),
                         "TESTING": True}).test_client()
    [seq] = client.get("/api/sequences").get_json()["sequences"]
    assert seq["layout"] == "point_files" and seq["kind"] == "sequence" and not seq["has_images"]
    r = client.get(f"/api/frames/{seq['id']}/000000/points")
    assert r.status_code == 200 and int(r.headers["X-Point-Count"]) == len(scene.points)
    assert client.get(f"/api/frames/{seq['id']}/000000/image").status_code == 404
    car = max((o for o in scene.objects if o.label == "Car"), key=lambda o: np.count_nonzero(scene.point_ids == o.id))
    mine = scene.points[scene.point_ids == car.id, :3]
    click = mine[np.argmin(np.linalg.norm(mine - np.asarray(car.box.center), axis=1))]
    body = client.post(f"/api/frames/{seq['id']}/000000/oneclick", json={"point": click.tolist()}).get_json()
    fitted = Box3D(body["box"]["center"], body["box"]["size"], body["box"]["yaw"])
    assert bev_iou(fitted, car.box) > 0.7 and body["box"]["track_id"] is None  # offered: no track spent yet
    saved = client.put(f"/api/frames/{seq['id']}/000000/annotation", json={"revision": 0, "boxes": [body["box"]]})
    assert saved.get_json()["boxes"][0]["track_id"] is not None  # a sequence: kept, it starts a track


def test_sustechpoints_types_and_named_object_ids_become_classes_and_tracks(tmp_path):
    """Rider, Motor, Bus and the other SUSTechPOINTS types read as classes (they were all "(none)");
    an obj_id that is not a number is one track through the scene and goes back out as it came."""
    from latte.labels.sustech import type_label

    assert {t: type_label(t) for t in ("Rider", "Motor", "Bus", "BicycleRider", "PoliceCar", "ScooterRider",
                                       "Child", "LongVehicle", "Cone", "Car")} == {
        "Rider": "Cyclist", "Motor": "Cyclist", "Bus": "Van", "BicycleRider": "Cyclist", "PoliceCar": "Car",
        "ScooterRider": "Cyclist", "Child": "Pedestrian", "LongVehicle": "Truck", "Cone": None, "Car": "Car"}
    scenes = [make_scene(seed=s) for s in (5, 6)]
    scene_dir, labels = _sustech_scene(tmp_path / "data", scenes)
    for k in range(2):  # string ids, as SUSTechPOINTS' own scenes have them, and its rider types
        path = scene_dir / "label" / f"{k:06d}.json"
        objects = json.loads(path.read_text())
        objects = objects if isinstance(objects, list) else objects["objs"]
        for o in objects:
            o["obj_id"] = f"obj-{o['obj_id']}"
            o["obj_type"] = {"Cyclist": "Rider", "Pedestrian": "Child"}.get(o["obj_type"], o["obj_type"])
        path.write_text(json.dumps(objects))
    dataset = Dataset.discover(tmp_path / "data")
    [seq] = dataset.sequences.values()
    store = AnnotationStore(tmp_path / "ann")
    import_sequence(dataset, store, seq.id, "sustechpoints")
    first, second = (store.load(seq.id, f).boxes for f in seq.frame_ids)
    assert all(b.track_id is not None and b.label is not None for b in (*first, *second))
    ids = {b.attributes["sustech"]["obj_id"]: b.track_id for b in (*first, *second)}
    for b in (*first, *second):
        assert ids[b.attributes["sustech"]["obj_id"]] == b.track_id  # one track per obj_id, both frames
    assert len(set(ids.values())) == len(ids)
    out = json.loads(export_sequence(dataset, store, seq.id, "sustechpoints").files[f"label/{seq.frame_ids[0]}.json"])
    assert sorted(o["obj_id"] for o in out) == sorted(b.attributes["sustech"]["obj_id"] for b in first)
