"""Point-wise labels: the first pass from the boxes and the ground, the painted points over it, saved
with the frame's revision (history, restore, conflicts), served, and SemanticKITTI's .label files out
and in bit for bit."""

from __future__ import annotations

import base64
import json

import numpy as np
import pytest
from synthetic_data import SYN_SEQ

from latte.annotation import BoxAnnotation
from latte.dataset import Dataset
from latte.exchange import export_sequence, import_sequence
from latte.frame import read_frame
from latte.geometry import Box3D
from latte.point_labels import (
    LABEL_SET,
    ROAD,
    PaintedLabels,
    PointLabelError,
    first_pass,
    from_label_file,
    labels_of,
    to_label_file,
)
from latte.store import AnnotationStore, ConflictError

FRAME = "0000000000"


def _truth(synthetic_root, frame=FRAME):
    drive = synthetic_root / "2000_01_01" / SYN_SEQ
    objects = json.loads((drive / "truth" / f"{frame}.json").read_text())["objects"]
    return [o for o in objects if o["label"] in ("Car", "Pedestrian", "Cyclist", "Truck", "Van")]


def _boxes(objects):
    return [BoxAnnotation(f"b{o['id']}", Box3D(o["center"], o["size"], o["yaw"]), o["label"],
                          track_id=o["track_id"]) for o in objects]


def test_the_first_pass_labels_box_points_by_class_and_track_and_the_ground_as_road(synthetic_root):
    dataset = Dataset.discover(synthetic_root)
    ref = dataset.frame(SYN_SEQ, FRAME)
    frame = read_frame(ref.velodyne)
    boxes = _boxes(_truth(synthetic_root))
    semantic, instance = first_pass(frame.points, frame.ground, boxes)
    assert semantic.dtype == np.uint16 and len(semantic) == len(frame.points)
    assert np.all(semantic[frame.ground & (instance == 0)] == ROAD)
    car = next(b for b in boxes if b.label == "Car")
    inside = car.box.contains(frame.points[:, :3].astype(np.float64))
    assert inside.sum() > 30 and np.all(semantic[inside] == 10) and np.all(instance[inside] == car.track_id + 1)
    free = ~frame.ground & ~np.any([b.box.contains(frame.points[:, :3].astype(np.float64)) for b in boxes], axis=0)
    assert np.all(semantic[free] == 0) and np.all(instance[free] == 0)
    painted = PaintedLabels(np.flatnonzero(inside)[:10], np.full(10, 50), np.zeros(10))  # "building", by hand
    semantic2, _ = labels_of(frame.points, frame.ground, boxes, painted)
    assert np.all(semantic2[painted.indices] == 50) and np.sum(semantic2 != semantic) == 10


def test_painted_labels_are_checked():
    with pytest.raises(PointLabelError, match="not in the label set"):
        PaintedLabels([1, 2], [10, 9], [0, 0], known=frozenset(LABEL_SET))
    with pytest.raises(PointLabelError, match="sorted, unique"):
        PaintedLabels([2, 1], [10, 10], [0, 0])
    with pytest.raises(PointLabelError, match="one of each"):
        PaintedLabels([1], [10, 10], [0])
    with pytest.raises(PointLabelError, match="the scan has 5 points"):
        PaintedLabels([1, 7], [10, 10], [0, 0]).check_points(5)
    with pytest.raises(PointLabelError, match="base64"):
        PaintedLabels.from_wire({"indices": "!!", "semantic": "", "instance": ""})


def test_painted_labels_save_with_the_revision_and_come_back_with_restore(tmp_path):
    store = AnnotationStore(tmp_path)
    rng = np.random.default_rng(0)
    idx = np.sort(rng.choice(120_000, 20_000, replace=False))
    painted = PaintedLabels(idx, rng.choice([40, 48, 70], len(idx)), np.zeros(len(idx)))
    first = store.save("s", "f", 0, [], painted=painted)
    assert first.painted == 1 and store.painted(store.load("s", "f")).same_as(painted)
    size = (tmp_path / "s" / "labels" / "f" / "1.npz").stat().st_size
    assert size <= 100_000, size  # 20,000 points painted by hand
    box = BoxAnnotation("a", Box3D((5, 0, -1), (4, 2, 1.5), 0.0), "Car")
    second = store.save("s", "f", 1, [box])  # a save without painted keeps them
    assert second.painted == 1 and store.painted(second).same_as(painted)
    third = store.save("s", "f", 2, [box], painted=PaintedLabels.empty())  # all erased
    assert third.painted == 0 and len(store.painted(third)) == 0
    with pytest.raises(ConflictError):
        store.save("s", "f", 1, [], painted=painted)
    assert store.load("s", "f").revision == 3
    back = store.restore("s", "f", 3, 2)
    assert back.revision == 4 and store.painted(back).same_as(painted) and [b.id for b in back.boxes] == ["a"]


def _b64(values, dtype):
    return base64.b64encode(np.asarray(values, dtype=dtype).tobytes()).decode()


def test_the_routes_serve_the_labels_and_save_the_painted_points(client, synthetic_root):
    base = f"/api/frames/{SYN_SEQ}/{FRAME}"
    labels = client.get("/api/point_labels").get_json()
    assert {"id": 40, "name": "road", "colour": [255, 0, 255]} in labels["labels"] and 81 in labels["paint"]
    n = int(client.get(f"{base}/points").headers["X-Point-Count"])
    boxes = [b.to_json() for b in _boxes(_truth(synthetic_root))]
    body = client.post(f"{base}/point_labels", json={"boxes": boxes}).get_json()
    semantic = np.frombuffer(base64.b64decode(body["first_pass"]["semantic"]), "<u2")
    assert len(semantic) == n and set(np.unique(semantic)) >= {0, 10, ROAD}
    painted = {"indices": _b64([3, 5, 8], "<i4"), "semantic": _b64([70, 70, 80], "<u2"),
               "instance": _b64([0, 0, 0], "<u2")}
    r = client.put(f"{base}/annotation", json={"revision": 0, "boxes": boxes, "painted": painted})
    assert r.status_code == 200 and r.get_json()["painted"] == 1
    body = client.post(f"{base}/point_labels", json={}).get_json()
    assert np.frombuffer(base64.b64decode(body["painted"]["indices"]), "<i4").tolist() == [3, 5, 8]
    beyond = dict(painted, indices=_b64([3, 5, n], "<i4"))
    r = client.put(f"{base}/annotation", json={"revision": 1, "boxes": boxes, "painted": beyond})
    assert r.status_code == 400 and f"the scan has {n} points" in r.get_json()["detail"]
    unknown = dict(painted, semantic=_b64([70, 70, 9], "<u2"))
    assert client.put(f"{base}/annotation", json={"revision": 1, "boxes": boxes, "painted": unknown}).status_code == 400
    assert client.get(f"{base}/annotation").get_json()["revision"] == 1  # nothing changed


def test_semantickitti_labels_round_trip_bit_for_bit_on_real_frames(kitti_data, tmp_path):
    dataset = Dataset.discover(kitti_data)
    store = AnnotationStore(tmp_path / "a")
    import_sequence(dataset, store, "object-training", "kitti")
    seq = dataset.sequence("object-training")
    files = export_sequence(dataset, store, seq.id, "semantickitti").files
    ref = seq.frames[1]
    frame = read_frame(ref.velodyne)
    semantic, instance = from_label_file(files[f"labels/{ref.frame_id}.label"], len(frame.points))
    assert set(np.unique(semantic).tolist()) >= {0, 10, ROAD}  # the car, cyclist and truck of 000001, the road
    # Another tool's file: every point labelled, SemanticKITTI's moving classes too, instances in the high bits.
    rng = np.random.default_rng(1)
    ids = np.array(sorted(LABEL_SET))
    theirs_sem = rng.choice(ids, len(frame.points)).astype(np.uint16)
    theirs_ins = rng.integers(0, 2**16, len(frame.points)).astype(np.uint16)
    folder = tmp_path / "theirs"
    folder.mkdir()
    written = to_label_file(theirs_sem, theirs_ins)
    assert np.frombuffer(written, "<u4")[0] == (int(theirs_ins[0]) << 16) | int(theirs_sem[0])
    (folder / f"{ref.frame_id}.label").write_bytes(written)
    (folder / f"{seq.frames[2].frame_id}.label").write_bytes(written[:-4])  # one point short
    result = import_sequence(dataset, store, seq.id, "semantickitti", folder)
    assert result.imported == [ref.frame_id]
    assert any("holds" in note and "the scan has" in note for note in result.notes)
    again = export_sequence(dataset, store, seq.id, "semantickitti", with_scans=True).files
    assert again[f"labels/{ref.frame_id}.label"] == written  # bit for bit
    assert again[f"velodyne/{ref.frame_id}.bin"] == ref.velodyne.read_bytes()
    assert again[f"labels/{seq.frames[2].frame_id}.label"] == files[f"labels/{seq.frames[2].frame_id}.label"]
    second = import_sequence(dataset, store, seq.id, "semantickitti", folder)  # painted already: kept
    assert second.imported == [] and any("--force" in n for n in second.notes)


def test_camera_masks_label_the_points_they_hold_outside_every_box(client, synthetic_root, tmp_path):
    """The masks file is the first pass's third source: a car in the camera's view, with no box, is car."""
    base = f"/api/frames/{SYN_SEQ}/{FRAME}"
    drive = synthetic_root / "2000_01_01" / SYN_SEQ
    ids = np.load(drive / "truth" / f"{FRAME}_point_ids.npy")
    body = client.post(f"{base}/point_labels", json={"boxes": []}).get_json()
    semantic = np.frombuffer(base64.b64decode(body["first_pass"]["semantic"]), "<u2")
    instance = np.frombuffer(base64.b64decode(body["first_pass"]["instance"]), "<u2")
    cars = [o for o in _truth(synthetic_root) if o["label"] == "Car"]
    shares = [np.mean(semantic[ids == o["id"]] == 10) for o in cars if np.count_nonzero(ids == o["id"]) > 100]
    assert max(shares) > 0.7  # the camera's car, its points labelled car without a box
    held = semantic == 10
    assert np.all(instance[held] > 0)
    dataset = Dataset.discover(synthetic_root)
    store = AnnotationStore(tmp_path / "a")
    store.save(SYN_SEQ, FRAME, 0, [])
    exported = export_sequence(dataset, store, SYN_SEQ, "semantickitti").files[f"labels/{FRAME}.label"]
    assert np.array_equal(np.frombuffer(exported, "<u4") & 0xFFFF, semantic)  # the export says the same


def test_a_semantickitti_export_writes_as_it_goes_and_resumes(synthetic_root, tmp_path, capsys):
    from app.cli import main as cli_main

    store = AnnotationStore(tmp_path / "a")
    frames = ["0000000000", "0000000001"]
    for frame in frames:
        store.save(SYN_SEQ, frame, 0, [])
    args = ["export", "--data", str(synthetic_root), "--annotations", str(tmp_path / "a"), "--format",
            "semantickitti", "--out", str(tmp_path / "out"), "--with-scans"]
    assert cli_main(args) == 0
    labels = {f: tmp_path / "out" / SYN_SEQ / "labels" / f"{f}.label" for f in frames}
    assert all(p.is_file() for p in labels.values())
    assert (tmp_path / "out" / SYN_SEQ / "velodyne" / f"{frames[0]}.bin").is_file()
    stamps = {f: p.stat().st_mtime_ns for f, p in labels.items()}
    capsys.readouterr()
    assert cli_main(args) == 0  # nothing changed: nothing written again
    assert "2 frame(s) skipped" in capsys.readouterr().out
    assert {f: p.stat().st_mtime_ns for f, p in labels.items()} == stamps
    store.save(SYN_SEQ, frames[1], 1, [BoxAnnotation("x", Box3D((8, 0, -1), (4, 2, 1.5), 0.0), "Car")])
    assert cli_main(args) == 0  # the frame saved since is written again, the other one left as it was
    assert "1 frame(s) skipped" in capsys.readouterr().out
    assert labels[frames[0]].stat().st_mtime_ns == stamps[frames[0]]
    assert labels[frames[1]].stat().st_mtime_ns != stamps[frames[1]]


def test_a_recording_s_own_label_set_labels_its_points(synthetic_root, tmp_path):
    """The class configuration names the label set: a recording's latte.toml with three labels of its own."""
    import shutil

    from app import create_app

    data = tmp_path / "d"
    shutil.copytree(synthetic_root, data)
    drive = data / "2000_01_01" / SYN_SEQ
    (drive / "latte.toml").write_text(
        '[classes]\npoint_labels = { 0 = ["unlabeled", 0, 0, 0], 1 = ["vehicle", 255, 0, 0], '
        '2 = ["floor", 0, 0, 255] }\n'
        'class_labels = { Car = 1, Van = 1, Truck = 1, Tram = 1, Pedestrian = 0, Person_sitting = 0, Cyclist = 0 }\n'
        'ground_label = 2\n')
    client = create_app({"DATA_DIR": str(data), "ANNOTATIONS_DIR": str(tmp_path / "a"), "TESTING": True}).test_client()
    base = f"/api/frames/{SYN_SEQ}/{FRAME}"
    boxes = [b.to_json() for b in _boxes(_truth(synthetic_root))]
    body = client.post(f"{base}/point_labels", json={"boxes": boxes}).get_json()
    assert [entry["name"] for entry in body["label_set"]["labels"]] == ["unlabeled", "vehicle", "floor"]
    semantic = np.frombuffer(base64.b64decode(body["first_pass"]["semantic"]), "<u2")
    assert set(np.unique(semantic).tolist()) <= {0, 1, 2} and {1, 2} <= set(np.unique(semantic).tolist())
    painted = {"indices": _b64([3], "<i4"), "semantic": _b64([10], "<u2"), "instance": _b64([0], "<u2")}
    r = client.put(f"{base}/annotation", json={"revision": 0, "boxes": boxes, "painted": painted})
    assert r.status_code == 400 and "not in the label set" in r.get_json()["detail"]  # SemanticKITTI's car is not
    painted["semantic"] = _b64([2], "<u2")
    assert client.put(f"{base}/annotation", json={"revision": 0, "boxes": boxes, "painted": painted}).status_code == 200
    store = AnnotationStore(tmp_path / "a")
    labels = export_sequence(Dataset.discover(data), store, SYN_SEQ, "semantickitti").files[f"labels/{FRAME}.label"]
    assert np.array_equal(np.frombuffer(labels, "<u4") & 0xFFFF, np.where(np.arange(len(semantic)) == 3, 2, semantic))


def test_the_json_export_carries_the_point_labels_and_a_pcd_scan_its_label_field(synthetic_root, tmp_path):
    import io
    import zlib

    from pypcd4 import PointCloud

    from latte.pointfiles import load_pcd

    dataset = Dataset.discover(synthetic_root)
    store = AnnotationStore(tmp_path / "a")
    boxes = _boxes(_truth(synthetic_root))
    painted = PaintedLabels(np.arange(100, 160), np.full(60, 70), np.zeros(60))
    store.save(SYN_SEQ, FRAME, 0, boxes, painted=painted)
    frame = read_frame(dataset.frame(SYN_SEQ, FRAME).velodyne)
    from latte.exchange.semantic import masks_of

    seq = dataset.sequence(SYN_SEQ)  # the recording's masks file takes part, as the export reads it
    want_sem, want_ins = labels_of(frame.points, frame.ground, store.load(SYN_SEQ, FRAME).boxes, painted,
                                   masks_of(seq, seq.frame(FRAME), frame))

    doc = json.loads(export_sequence(dataset, store, SYN_SEQ, "json").files[f"{SYN_SEQ}.json"])
    carried = doc["frames"][FRAME]["point_labels"]
    assert carried["count"] == len(frame.points) and carried["encoding"] == "zlib"
    unpack = lambda text: np.frombuffer(zlib.decompress(base64.b64decode(text)), "<u2")  # noqa: E731
    assert np.array_equal(unpack(carried["semantic"]), want_sem)
    assert np.array_equal(unpack(carried["instance"]), want_ins)
    assert len(carried["semantic"]) < 0.2 * 2 * len(frame.points)
    path = tmp_path / "export.json"
    path.write_text(json.dumps(doc))
    fresh = AnnotationStore(tmp_path / "b")  # imported elsewhere: the painted points come back
    assert import_sequence(dataset, fresh, SYN_SEQ, "json", path).imported == [FRAME]
    assert store.painted(store.load(SYN_SEQ, FRAME)).same_as(fresh.painted(fresh.load(SYN_SEQ, FRAME)))
    doc["frames"][FRAME]["point_labels"] = {"count": 2, "semantic": _b64([1, 2], "<u2"),
                                            "instance": _b64([0, 0], "<u2")}  # two labels for a whole scan
    path.write_text(json.dumps(doc))
    other = AnnotationStore(tmp_path / "c")
    result = import_sequence(dataset, other, SYN_SEQ, "json", path)
    assert result.imported == [FRAME] and any(f"the scan has {len(frame.points)} points" in n for n in result.notes)
    assert len(other.load(SYN_SEQ, FRAME).boxes) == len(boxes) and len(other.painted(other.load(SYN_SEQ, FRAME))) == 0

    files = export_sequence(dataset, store, SYN_SEQ, "sustechpoints", with_scans=True).files
    cloud = PointCloud.from_fileobj(io.BytesIO(files[f"lidar/{FRAME}.pcd"]))
    assert list(cloud.fields) == ["x", "y", "z", "intensity", "label", "instance"]
    assert np.array_equal(cloud.numpy(("label",))[:, 0].astype(np.uint16), want_sem)
    assert np.array_equal(cloud.numpy(("instance",))[:, 0].astype(np.uint16), want_ins)
    pcd = tmp_path / "scan.pcd"
    pcd.write_bytes(files[f"lidar/{FRAME}.pcd"])
    assert np.allclose(load_pcd(pcd), frame.points[:, :4])  # the tool reads its own file back
