import io
import json
import zipfile

import numpy as np
import pytest
from synthetic_data import SYN_SEQ

from app.cli import main as cli_main
from latte.annotation import BoxAnnotation
from latte.dataset import Dataset, load_calibration
from latte.exchange import ExchangeError, export_sequence, import_sequence
from latte.frame import read_frame
from latte.geometry import Box3D, bev_iou
from latte.labels.classes import CLASSES
from latte.labels.kitti import object_to_box, parse_label_line, project_box_2d, read_label_file
from latte.labels.tracking import parse_tracking_line
from latte.oneclick import one_click
from latte.store import AnnotationStore


def _iou_2d(a, b):
    iw = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    ih = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = iw * ih
    return inter / ((a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter)


@pytest.fixture()
def kitti_round_trip(kitti_object, tmp_path):
    dataset = Dataset.discover(kitti_object)
    store = AnnotationStore(tmp_path / "ann")
    imported = import_sequence(dataset, store, "object-training", "kitti")
    assert len(imported.imported) == 14
    return dataset, store, export_sequence(dataset, store, "object-training", "kitti")


def test_kitti_import_then_export_reproduces_every_field(kitti_object, kitti_round_trip):
    _, _, exported = kitti_round_trip
    assert exported.notes == []
    for name, payload in exported.files.items():
        original = read_label_file(kitti_object / name)
        again = [parse_label_line(line) for line in payload.decode().splitlines()]
        key = lambda o: (o.type == "DontCare", o.bbox)  # noqa: E731  DontCare lines come last in exports
        assert len(again) == len(original), name
        for a, b in zip(sorted(original, key=key), sorted(again, key=key), strict=True):
            assert a.type == b.type and a.occluded == b.occluded
            assert a.truncated == pytest.approx(b.truncated, abs=0.01)
            assert a.alpha == pytest.approx(b.alpha, abs=0.01)
            assert a.rotation_y == pytest.approx(b.rotation_y, abs=0.01)
            assert np.allclose(a.bbox, b.bbox, atol=0.01)
            assert np.allclose(a.dimensions, b.dimensions, atol=0.01)
            assert np.allclose(a.location, b.location, atol=0.01)


def test_dontcare_regions_survive(kitti_object, kitti_round_trip):
    _, store, exported = kitti_round_trip
    original = [o.bbox for o in read_label_file(kitti_object / "label_2" / "000001.txt") if o.is_dontcare]
    assert len(store.load("object-training", "000001").dontcare) == len(original) == 4
    again = [parse_label_line(line) for line in exported.files["label_2/000001.txt"].decode().splitlines()]
    assert [o.bbox for o in again if o.is_dontcare] == original


def test_projected_2d_boxes_match_the_hand_drawn_ones(kitti_object):
    """A low overlap would mean the calibration path is wrong (measured on the 14 frames: vehicles mean
    IoU 0.988, least 0.963; everything 0.950, least 0.568)."""
    dataset = Dataset.discover(kitti_object)
    ious = []
    for ref in dataset.sequence("object-training").frames:
        calib = load_calibration(ref)
        for obj in read_label_file(ref.label):
            if not obj.is_dontcare:
                bbox, truncation = project_box_2d(object_to_box(obj, calib), calib, (1242, 375))
                ious.append((obj.type, _iou_2d(bbox, obj.bbox)))
    vehicles = [iou for kind, iou in ious if kind in ("Car", "Van", "Truck")]
    assert len(vehicles) == 42 and np.mean(vehicles) > 0.97 and min(vehicles) > 0.9
    # A person's 3D box is wider than the body its rectangle is drawn round (arms, a stride):
    # 000015's person 7.6 m away, one hand out, projects 140 px wide around an 80 px rectangle.
    assert np.mean([iou for _, iou in ious]) > 0.93 and min(iou for _, iou in ious) > 0.5


def test_moved_box_gets_a_projected_2d_box(kitti_round_trip):
    dataset, store, _ = kitti_round_trip
    ann = store.load("object-training", "000001")
    truck = next(b for b in ann.boxes if b.label == "Truck")
    moved = BoxAnnotation(truck.id, Box3D(truck.box.center, truck.box.size, truck.box.yaw + 0.2), truck.label,
                          attributes=truck.attributes)
    store.save("object-training", "000001", ann.revision, [moved])
    line = export_sequence(dataset, store, "object-training", "kitti").files["label_2/000001.txt"].decode()
    obj = parse_label_line(line.splitlines()[0])
    original = (599.41, 156.40, 629.75, 189.25)
    assert obj.bbox != original and _iou_2d(obj.bbox, original) > 0.3  # recomputed, still the same truck


def test_one_click_box_exports_and_reads_back_exactly(kitti_object, tmp_path):
    dataset = Dataset.discover(kitti_object)
    ref = dataset.frame("object-training", "000003")
    calib = load_calibration(ref)
    car = object_to_box(read_label_file(ref.label)[0], calib)
    index = read_frame(ref.velodyne).index
    fitted = one_click(index, index.object_xyz[np.argmin(np.linalg.norm(index.object_xyz - car.center, axis=1))]).box
    store = AnnotationStore(tmp_path)
    store.save("object-training", "000003", 0, [BoxAnnotation("c1", fitted, "Car", source="oneclick")])
    line = export_sequence(dataset, store, "object-training", "kitti").files["label_2/000003.txt"].decode()
    back = object_to_box(parse_label_line(line.splitlines()[0]), calib)
    assert np.allclose(back.center, fitted.center, atol=1e-3)
    assert np.allclose(back.size, fitted.size, atol=1e-3)
    assert abs(np.angle(np.exp(1j * (back.yaw - fitted.yaw)))) < 1e-3


def test_unlabelled_and_out_of_view_boxes_are_reported_not_written(kitti_object, tmp_path):
    dataset = Dataset.discover(kitti_object)
    store = AnnotationStore(tmp_path)
    boxes = [
        BoxAnnotation("a", Box3D((12, 0, -0.9), (4, 1.7, 1.5), 0), None),
        BoxAnnotation("b", Box3D((-12, 0, -0.9), (4, 1.7, 1.5), 0), "Car"),  # behind the camera
        BoxAnnotation("c", Box3D((15, 1, -0.9), (4, 1.7, 1.5), 0), "Van"),
    ]
    store.save("object-training", "000000", 0, boxes)
    result = export_sequence(dataset, store, "object-training", "kitti")
    lines = result.files["label_2/000000.txt"].decode().splitlines()
    assert [line.split()[0] for line in lines] == ["Van"]
    assert len(result.notes) == 2
    assert "box a has no label" in result.notes[0] and "outside the camera" in result.notes[1]


def test_import_never_overwrites_saved_work_without_force(kitti_object, tmp_path):
    dataset = Dataset.discover(kitti_object)
    store = AnnotationStore(tmp_path)
    mine = BoxAnnotation("mine", Box3D((10, 0, -1), (4, 2, 1.5), 0), "Car")
    store.save("object-training", "000002", 0, [mine])
    result = import_sequence(dataset, store, "object-training", "kitti")
    assert "000002" not in result.imported and any("has saved work" in n for n in result.notes)
    assert store.load("object-training", "000002").boxes == (mine,)
    import_sequence(dataset, store, "object-training", "kitti", force=True)
    assert store.load("object-training", "000002").revision == 2
    assert store.history("object-training", "000002")[0]["boxes"][0]["id"] == "mine"  # kept in the history


def _synthetic_with_tracks(synthetic_root, tmp_path):
    dataset = Dataset.discover(synthetic_root)
    store = AnnotationStore(tmp_path / "ann")
    seq = dataset.sequence(SYN_SEQ)
    for ref in seq.frames:
        truth = json.loads((seq.root / "truth" / f"{ref.frame_id}.json").read_text())["objects"]
        boxes = [BoxAnnotation(f"t{o['track_id']}", Box3D(o["center"], o["size"], o["yaw"]), o["label"],
                               track_id=o["track_id"], source="manual")
                 for o in truth if o["track_id"] is not None]
        store.save(SYN_SEQ, ref.frame_id, 0, boxes, [(10.0, 20.0, 30.0, 40.0)])
    return dataset, store


@pytest.mark.parametrize("fmt", ["kitti_tracking", "json"])
def test_round_trips_keep_track_ids(synthetic_root, tmp_path, fmt):
    dataset, store = _synthetic_with_tracks(synthetic_root, tmp_path)
    exported = export_sequence(dataset, store, SYN_SEQ, fmt)
    [(name, payload)] = exported.files.items()
    source = tmp_path / name.replace("/", "_")
    source.write_bytes(payload)
    fresh = AnnotationStore(tmp_path / "fresh")
    result = import_sequence(dataset, fresh, SYN_SEQ, fmt, source)
    assert len(result.imported) == 3
    for frame in dataset.sequence(SYN_SEQ).frame_ids:
        before = store.load(SYN_SEQ, frame)
        after = fresh.load(SYN_SEQ, frame)
        assert after.dontcare == before.dontcare
        written = {b.track_id: b for b in before.boxes if fmt == "json" or _in_view(dataset, frame, b)}
        got = {b.track_id: b for b in after.boxes}
        assert set(got) == set(written)
        for track, box in got.items():
            assert box.label == written[track].label
            assert bev_iou(box.box, written[track].box) > 0.99


def _in_view(dataset, frame, box):
    ref = dataset.frame(SYN_SEQ, frame)
    return project_box_2d(box.box, load_calibration(ref), (1242, 375)) is not None


def test_tracking_file_format(synthetic_root, tmp_path):
    dataset, store = _synthetic_with_tracks(synthetic_root, tmp_path)
    text = export_sequence(dataset, store, SYN_SEQ, "kitti_tracking").files[f"label_02/{SYN_SEQ}.txt"].decode()
    items = [parse_tracking_line(line) for line in text.splitlines()]
    assert {i.frame for i in items} == {0, 1, 2}
    assert all(i.track_id == -1 for i in items if i.object.is_dontcare)
    assert all(i.object.truncated in (0.0, 1.0, 2.0) for i in items if not i.object.is_dontcare)


def test_bad_requests(kitti_object, tmp_path):
    dataset = Dataset.discover(kitti_object)
    store = AnnotationStore(tmp_path)
    with pytest.raises(ExchangeError, match="unknown format"):
        export_sequence(dataset, store, "object-training", "csv")
    with pytest.raises(ExchangeError, match="needs the file"):
        import_sequence(dataset, store, "object-training", "json")
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "something else"}')
    with pytest.raises(ExchangeError, match="not a latte annotations export"):
        import_sequence(dataset, store, "object-training", "json", bad)


def test_export_route_is_a_zip(client):
    box = {"id": "b1", "label": "Car", "center": [12, 1, -0.9], "size": [4, 1.7, 1.5], "yaw": 0.1, "track_id": 4}
    client.put(f"/api/frames/{SYN_SEQ}/0000000001/annotation", json={"revision": 0, "boxes": [box]})
    r = client.get(f"/api/sequences/{SYN_SEQ}/export?format=kitti_tracking")
    assert r.status_code == 200 and r.mimetype == "application/zip"
    archive = zipfile.ZipFile(io.BytesIO(r.data))
    [line] = archive.read(f"label_02/{SYN_SEQ}.txt").decode().splitlines()
    assert line.startswith("1 4 Car ")
    assert client.get(f"/api/sequences/{SYN_SEQ}/export?format=xml").status_code == 400
    assert client.get("/api/sequences/nope/export?format=kitti").status_code == 404


def test_cli_import_and_export(kitti_object, tmp_path, capsys):
    args = ["--data", str(kitti_object), "--annotations", str(tmp_path / "ann")]
    assert cli_main(["import", *args, "--sequence", "object-training"]) == 0
    assert cli_main(["export", *args, "--format", "kitti", "--out", str(tmp_path / "out")]) == 0
    assert len(list((tmp_path / "out" / "object-training" / "label_2").glob("*.txt"))) == 14
    assert cli_main(["import", *args, "--sequence", "missing"]) == 2
    assert "no sequence 'missing'" in capsys.readouterr().err


def test_a_box_given_a_track_id_on_export_is_written_and_said_so(synthetic_root, tmp_path, capsys):
    box = BoxAnnotation("nt", Box3D((12, 1, -0.9), (4, 1.7, 1.5), 0.1), "Car")  # no track id
    store = AnnotationStore(tmp_path / "ann")
    store.save(SYN_SEQ, "0000000001", 0, [box])
    result = export_sequence(Dataset.discover(synthetic_root), store, SYN_SEQ, "kitti_tracking")
    [line] = result.files[f"label_02/{SYN_SEQ}.txt"].decode().splitlines()
    assert line.startswith("1 0 Car ") and result.notes == []
    assert result.remarks == [f"{SYN_SEQ}/0000000001: box nt has no track id; written as track 0"]
    args = ["--data", str(synthetic_root), "--annotations", str(tmp_path / "ann"), "--out", str(tmp_path / "o")]
    assert cli_main(["export", *args, "--format", "kitti_tracking"]) == 0
    out = capsys.readouterr().out
    assert "written: " in out and "not written" not in out and "0 box(es) left out" in out


def test_help_names_only_what_exists(capsys):
    with pytest.raises(SystemExit):
        cli_main(["demo", "--help"])
    text = capsys.readouterr().out
    assert "tools.detection.train" in text and "train_maskrcnn" not in text


def test_kitti_export_then_import_round_trips_on_synthetic_data(synthetic_root, tmp_path):
    """The same round trip as on the real object frames, on a recording made here (no real data needed)."""
    dataset = Dataset.discover(synthetic_root)
    store = AnnotationStore(tmp_path / "ann")
    drive = synthetic_root / "2000_01_01" / SYN_SEQ
    objects = json.loads((drive / "truth" / "0000000000.json").read_text())["objects"]
    boxes = [BoxAnnotation(f"o{o['id']}", Box3D(o["center"], o["size"], o["yaw"]), o["label"])
             for o in objects if o["label"] in ("Car", "Van", "Truck", "Pedestrian", "Cyclist")]
    store.save(SYN_SEQ, "0000000000", 0, boxes)
    exported = export_sequence(dataset, store, SYN_SEQ, "kitti")
    in_view = len(boxes) - len(exported.notes)
    assert in_view >= 4 and all("outside the camera" in n for n in exported.notes)
    labels = tmp_path / "label_2"
    labels.mkdir()
    (labels / "0000000000.txt").write_bytes(exported.files["label_2/0000000000.txt"])
    again = AnnotationStore(tmp_path / "again")
    assert import_sequence(dataset, again, SYN_SEQ, "kitti", labels).imported == ["0000000000"]
    back = again.load(SYN_SEQ, "0000000000").boxes
    assert len(back) == in_view
    for b in back:
        original = min(boxes, key=lambda o: np.linalg.norm(np.subtract(o.box.center, b.box.center)))
        assert b.label == original.label
        assert np.allclose(b.box.center, original.box.center, atol=2e-3)
        assert np.allclose(b.box.size, original.box.size, atol=2e-3)
        assert abs(np.angle(np.exp(1j * (b.box.yaw - original.box.yaw)))) < 2e-3


@pytest.mark.parametrize("kitti", [{"geometry": "x"}, {"geometry": [1, 2, 3, 4, 5, 6, 7]}, {"bbox": [1, 2]},
                                   {"occluded": "a"}, {"truncated": -3}, {"alpha": True}, "kitti"])
def test_malformed_kitti_attributes_are_reported_not_a_crash(client, kitti):
    good = {"id": "g", "label": "Car", "center": [12, 1, -0.9], "size": [4, 1.7, 1.5], "yaw": 0.1}
    bad = {**good, "id": "b", "center": [15, -3, -0.9], "attributes": {"kitti": kitti}}
    assert client.put(f"/api/frames/{SYN_SEQ}/0000000000/annotation",
                      json={"revision": 0, "boxes": [good, bad]}).status_code == 200
    r = client.get(f"/api/sequences/{SYN_SEQ}/export?format=kitti")
    assert r.status_code == 200 and r.headers["X-Export-Notes"] == "1"
    archive = zipfile.ZipFile(io.BytesIO(r.data))
    assert len(archive.read("label_2/0000000000.txt").decode().splitlines()) == 1  # the good box
    assert "box b: attributes.kitti is malformed" in archive.read("export_notes.txt").decode()


def _kitti_numbers_check(line: str, fields: int, image_size: tuple[int, int]) -> list[float]:
    """Every number of a written KITTI line is finite and its 2D box lies inside the image."""
    values = [float(v) for v in line.split()[-14:]]  # truncated ... rotation_y, no score
    assert len(line.split()) >= fields and all(np.isfinite(values)), line
    truncated, occluded, alpha, left, top, right, bottom = values[:7]
    width, height = image_size
    assert 0 <= left <= right <= width - 1 and 0 <= top <= bottom <= height - 1, line
    assert occluded in (0, 1, 2, 3) and -np.pi <= alpha <= np.pi, line
    return values


def _awkward_boxes(frame_id: str) -> list[BoxAnnotation]:
    """Boxes a recording has that cross the camera's near plane (a van alongside, 0.3-0.5 m in front of the
    camera), lie wholly behind it, or beside the image."""
    boxes = []
    for k, (x, y) in enumerate([(0.3, -3.3), (0.5, 3.0), (-1.5, -2.5), (2.0, -2.2), (4.0, 1.8), (0.0, 0.0)]):
        boxes.append(BoxAnnotation(f"{frame_id}-near{k}", Box3D((x, y, -0.9), (5.1, 1.9, 2.2), 0.05 * k), "Van"))
    boxes.append(BoxAnnotation(f"{frame_id}-behind", Box3D((-12.0, 0.5, -0.9), (4.0, 1.7, 1.5), 0.0), "Car"))
    boxes.append(BoxAnnotation(f"{frame_id}-aside", Box3D((1.0, 25.0, -0.9), (4.0, 1.7, 1.5), 0.3), "Car"))
    return boxes


def _export_checked(dataset, store, seq, written: int, out_of_view: int) -> None:
    """Both KITTI formats: every line parses with finite numbers and an in-image 2D box; each box is a
    line or a note; the notes are the boxes out of the camera's view."""
    for fmt, fields in (("kitti", 15), ("kitti_tracking", 17)):
        result = export_sequence(dataset, store, seq.id, fmt)
        lines = [line for payload in result.files.values() for line in payload.decode().splitlines()]
        ref = seq.frames[0]
        size = load_calibration(ref).image_size or (1242, 375)
        for line in lines:
            _kitti_numbers_check(line, fields, size)
            obj = parse_tracking_line(line).object if fmt == "kitti_tracking" else parse_label_line(line)
            assert obj.type != "DontCare"
        assert len(lines) + len(result.notes) == written, fmt
        assert len(result.notes) >= out_of_view and all("outside the camera's view" in n for n in result.notes)


def test_every_kitti_line_of_the_real_drive_is_finite_and_in_the_image(kitti_data, tmp_path):
    """The real drive's 30 frames: every proposal of each frame, and boxes alongside, behind and beside
    the camera, exported to KITTI object and tracking labels (`nan` was written for 15 label files)."""
    from latte.proposals import propose

    dataset = Dataset.discover(kitti_data)
    seq = dataset.sequence("2011_09_26_drive_unknown_sync")
    store = AnnotationStore(tmp_path / "ann")
    written = 0
    for ref in seq.frames:
        frame = read_frame(ref.velodyne)
        boxes = [BoxAnnotation(f"p{k}", p.box, p.label, track_id=k) for k, p in enumerate(propose(frame.index))]
        boxes += _awkward_boxes(ref.frame_id)
        store.save(seq.id, ref.frame_id, 0, boxes)
        written += len(boxes)
    _export_checked(dataset, store, seq, written, 2 * len(seq.frames))
    near = export_sequence(dataset, store, seq.id, "kitti").files["label_2/0000000000.txt"].decode()
    assert "nan" not in near and "inf" not in near


def test_every_kitti_line_of_the_demo_is_finite_and_in_the_image(tmp_path):
    """The demo's truth boxes and the awkward ones, the same checks."""
    from latte.cli import make_demo_data

    root = make_demo_data(tmp_path / "demo", frames=4)
    dataset = Dataset.discover(root)
    [seq] = dataset.sequences.values()
    store = AnnotationStore(tmp_path / "ann")
    written = 0
    for ref in seq.frames:
        truth = json.loads((ref.velodyne.parents[2] / "truth" / f"{ref.frame_id}.json").read_text())
        boxes = [BoxAnnotation(f"t{k}", Box3D(b["center"], b["size"], b["yaw"]), b["label"], track_id=k)
                 for k, b in enumerate(truth["objects"]) if b["label"] in CLASSES]  # not the walls
        boxes += _awkward_boxes(ref.frame_id)
        store.save(seq.id, ref.frame_id, 0, boxes)
        written += len(boxes)
    _export_checked(dataset, store, seq, written, 2 * len(seq.frames))


def test_verified_only_exports_just_the_checked_boxes_and_says_what_went_out_unchecked(
        synthetic_root, tmp_path, capsys, client):
    """Frames tracked and never reviewed were exported silently."""
    make = lambda k, **kw: BoxAnnotation(f"b{k}", Box3D((12.0 + 5 * k, 1.0, -0.9), (4.0, 1.7, 1.5), 0.1),  # noqa: E731
                                         "Car", track_id=k, **kw)
    boxes = [make(0, source="tracked"), make(1, source="tracked", verified=True), make(2, source="manual"),
             make(3, source="auto"), make(4, source="oneclick")]
    store = AnnotationStore(tmp_path / "ann")
    store.save(SYN_SEQ, "0000000001", 0, boxes)
    dataset = Dataset.discover(synthetic_root)
    everything = export_sequence(dataset, store, SYN_SEQ, "kitti_tracking")
    assert len(everything.files[f"label_02/{SYN_SEQ}.txt"].decode().splitlines()) == 5
    assert everything.unchecked == 3 and "3 unchecked machine-made box(es) written" in everything.summary()
    checked = export_sequence(dataset, store, SYN_SEQ, "kitti_tracking", verified_only=True)
    lines = checked.files[f"label_02/{SYN_SEQ}.txt"].decode().splitlines()
    assert sorted(int(line.split()[1]) for line in lines) == [1, 2]  # the verified one and the hand-drawn one
    assert "3 unchecked box(es) left out" in checked.summary()
    assert json.loads(export_sequence(dataset, store, SYN_SEQ, "json", verified_only=True)
                      .files[f"{SYN_SEQ}.json"])["frames"]["0000000001"]["boxes"][0]["id"] == "b1"
    args = ["--data", str(synthetic_root), "--annotations", str(tmp_path / "ann"), "--out", str(tmp_path / "o")]
    assert cli_main(["export", *args, "--format", "kitti", "--verified-only"]) == 0
    assert "3 unchecked box(es) left out" in capsys.readouterr().out
    assert cli_main(["export", *args, "--format", "kitti"]) == 0
    assert "3 unchecked machine-made box(es) written" in capsys.readouterr().out
    # the route: verified_only=1, the count in a header and in the notes
    client.put(f"/api/frames/{SYN_SEQ}/0000000001/annotation",
               json={"revision": 0, "boxes": [b.to_json() for b in boxes]})
    r = client.get(f"/api/sequences/{SYN_SEQ}/export?format=kitti&verified_only=1")
    assert r.status_code == 200 and r.headers["X-Export-Unchecked"] == "3"
    archive = zipfile.ZipFile(io.BytesIO(r.data))
    assert len(archive.read("label_2/0000000001.txt").decode().splitlines()) == 2
    assert "3 unchecked box(es) left out" in archive.read("export_notes.txt").decode()
    assert client.get(f"/api/sequences/{SYN_SEQ}/export?format=kitti&verified_only=yes").status_code == 400
