"""Sensor poses without OXTS: KISS-ICP odometry, its cache, the poses route, frame sets."""

import json
import math
import time

import jobs
import numpy as np
import pytest

from latte.dataset import Dataset
from latte.synthetic import make_drive, write_raw_sequence
from latte.tracking.poses import cached_poses, fingerprint, odometry_poses, sequence_poses

DRIVE_FRAMES = 8


@pytest.fixture(scope="module")
def drive(tmp_path_factory):
    """A synthetic street drive (8 m/s, slowly turning, no OXTS) in the KITTI raw layout, and its true poses."""
    scenes, truth = make_drive(n_frames=DRIVE_FRAMES)
    root = tmp_path_factory.mktemp("drive")
    write_raw_sequence(scenes, root)
    return root, truth


def _sequence(root):
    return next(iter(Dataset.discover(root).sequences.values()))


def test_odometry_follows_the_moving_sensor(drive):
    root, truth = drive
    poses = odometry_poses(_sequence(root))
    assert poses.source == "odometry"
    for k, ref in enumerate(_sequence(root).frames):
        est = poses.poses[ref.frame_id]
        assert np.linalg.norm(est[:3, 3] - truth[k][:3, 3]) <= 0.1, k
        yaw = math.atan2(est[1, 0], est[0, 0]) - math.atan2(truth[k][1, 0], truth[k][0, 0])
        assert abs(math.degrees(math.remainder(yaw, 2 * math.pi))) <= 0.5, k
    assert np.linalg.norm(truth[-1][:3, 3]) > 5  # it did move


def test_poses_are_cached_and_recomputed_when_a_scan_changes(drive, tmp_path):
    root, _ = drive
    seq = _sequence(root)
    first = sequence_poses(seq, tmp_path)
    path = tmp_path / "poses" / f"{seq.id}.json"
    assert json.loads(path.read_text())["fingerprint"] == fingerprint(seq)
    again = cached_poses(tmp_path, seq)
    assert again is not None
    assert all(np.allclose(again.poses[f], first.poses[f]) for f in first.poses)
    scan = seq.frames[-1].velodyne
    stat = scan.stat()
    import os

    os.utime(scan, ns=(stat.st_atime_ns, stat.st_mtime_ns + 10**9))  # the scan was replaced
    try:
        assert cached_poses(tmp_path, _sequence(root)) is None
    finally:
        os.utime(scan, ns=(stat.st_atime_ns, stat.st_mtime_ns))
    path.write_text("{not json")
    assert cached_poses(tmp_path, seq) is None  # a torn file is recomputed, never trusted


def test_a_frame_set_has_no_poses(kitti_object):
    frames = next(iter(Dataset.discover(kitti_object).sequences.values()))
    assert not frames.is_sequence
    with pytest.raises(ValueError, match="unrelated frames"):
        sequence_poses(frames, None)


def test_poses_route_computes_in_the_background(drive, tmp_path):
    from app import create_app

    root, truth = drive
    app = create_app({"DATA_DIR": str(root), "ANNOTATIONS_DIR": str(tmp_path / "ann"), "TESTING": True})
    client = app.test_client()
    seq = client.get("/api/sequences").get_json()["sequences"][0]
    assert seq["kind"] == "sequence"
    first = client.get(f"/api/sequences/{seq['id']}/poses")
    assert first.status_code == 202
    assert first.get_json()["state"] == "computing" and first.get_json()["total"] == DRIVE_FRAMES
    deadline = time.monotonic() + 120
    while (reply := client.get(f"/api/sequences/{seq['id']}/poses")).status_code == 202:
        assert time.monotonic() < deadline, "odometry never finished"
        time.sleep(0.2)
    assert reply.status_code == 200
    body = reply.get_json()
    assert body["source"] == "odometry" and set(body["poses"]) == set(seq["frames"])
    last = np.array(body["poses"][seq["frames"][-1]]).reshape(4, 4)
    assert np.linalg.norm(last[:3, 3] - truth[-1][:3, 3]) <= 0.1
    assert (tmp_path / "ann" / ".cache" / "poses" / f"{seq['id']}.json").is_file()
    assert client.get("/api/sequences/nope/poses").status_code == 404


def test_frame_sets_are_not_tracked_and_have_no_poses(kitti_object, tmp_path):
    from app import create_app

    client = create_app({"DATA_DIR": str(kitti_object.parent.parent), "ANNOTATIONS_DIR": str(tmp_path),
                         "TESTING": True}).test_client()
    frames = next(s for s in client.get("/api/sequences").get_json()["sequences"] if s["layout"] == "kitti_object")
    assert frames["kind"] == "frames"
    assert client.get(f"/api/sequences/{frames['id']}/poses").status_code == 422
    reply = client.post(f"/api/frames/{frames['id']}/000003/propagate", json={"to_frame": "000004"})
    assert reply.status_code == 422
    assert "unrelated frames" in reply.get_json()["detail"]


def test_tracking_while_the_sensor_moves_from_a_single_keyframe(drive, tmp_path):
    """One keyframe of truth (no velocity), tracked one frame on with the odometry poses: parked cars
    stay put, the car coming at 15 m/s is followed (bench/bench_ego_tracking.py says how closely), and
    no two tracks take the same object."""
    from latte.annotation import BoxAnnotation
    from latte.frame import read_frame
    from latte.geometry import bev_iou
    from latte.store import AnnotationStore
    from latte.synthetic import make_drive
    from latte.tracking.sequence import propagate_frames

    root, _ = drive
    dataset = Dataset.discover(root)
    seq = next(iter(dataset.sequences.values()))
    poses = sequence_poses(seq, tmp_path / "cache")
    scenes, _ = make_drive(n_frames=DRIVE_FRAMES)  # the same drive's truth (deterministic)
    good = total = 0
    for t in (2, 5):
        store = AnnotationStore(tmp_path / f"ann{t}")
        store.save(seq.id, seq.frames[t].frame_id, 0, [
            BoxAnnotation(f"o{o.id}", o.box, o.label, track_id=o.track_id, verified=True)
            for o in scenes[t].objects if o.is_object])
        result = propagate_frames(dataset, store, lambda r: read_frame(r.velodyne).index, seq.id,
                                  seq.frames[t].frame_id, seq.frames[t + 1].frame_id, poses=poses)
        truth = {o.track_id: o for o in scenes[t + 1].objects
                 if o.is_object and np.count_nonzero(scenes[t + 1].point_ids == o.id) >= 30}
        for box in result.boxes:
            if box.track_id in truth:
                obj = truth[box.track_id].box
                ok = math.dist(box.box.center[:2], obj.center[:2]) <= 0.3 and bev_iou(box.box, obj) >= 0.7
                good += ok
                total += 1
                if box.track_id == 1:  # the oncoming car, 1.5 m a frame: followed, not left where it was
                    assert not box.attributes.get("predicted")
                    assert math.dist(box.box.center[:2], obj.center[:2]) <= 1.0, (box.box, obj)
        boxes = [b.box for b in result.boxes]
        assert not [(i, j) for i in range(len(boxes)) for j in range(i) if bev_iou(boxes[i], boxes[j]) > 0.1]
    assert total >= 20 and good / total >= 0.8, (good, total)


def test_interpolation_fills_the_frames_between_keyframes(drive, tmp_path):
    """Keyframes of truth in frames 0 and 7: the frames between are filled along each track's motion
    and re-fitted; with save they become new revisions, never over a verified box."""
    from app import create_app
    from latte.annotation import BoxAnnotation
    from latte.geometry import bev_iou
    from latte.store import AnnotationStore
    from latte.synthetic import make_drive

    root, _ = drive
    scenes, _ = make_drive(n_frames=DRIVE_FRAMES)
    app = create_app({"DATA_DIR": str(root), "ANNOTATIONS_DIR": str(tmp_path / "ann"), "TESTING": True})
    client = app.test_client()
    seq = client.get("/api/sequences").get_json()["sequences"][0]
    frames = seq["frames"]
    store = AnnotationStore(tmp_path / "ann")
    for t in (0, DRIVE_FRAMES - 1):
        store.save(seq["id"], frames[t], 0, [BoxAnnotation(f"k{o.id}-{t}", o.box, o.label, track_id=o.track_id,
                                                           verified=True) for o in scenes[t].objects if o.is_object])
    held = [o for o in scenes[3].objects if o.track_id == 0][0]  # a verified box the save must keep
    store.save(seq["id"], frames[3], 0, [BoxAnnotation("mine", held.box, "Car", track_id=0, verified=True)])
    deadline = time.monotonic() + 120
    while client.get(f"/api/sequences/{seq['id']}/poses").status_code == 202:
        assert time.monotonic() < deadline
        time.sleep(0.2)
    good = total = 0
    for track in (0, 1, 2, 8):  # the car ahead, the oncoming car, a passing car, a parked car
        reply = client.post(f"/api/sequences/{seq['id']}/interpolate", json={"track_id": track})
        assert reply.status_code == 200, reply.get_json()
        body = reply.get_json()
        assert body["keyframes"] == [frames[0], frames[3], frames[-1]] if track == 0 else [frames[0], frames[-1]]
        assert body["written"] == []
        for frame_id, box in body["boxes"].items():
            assert box["source"] == "interpolated" and not box["verified"] and box["track_id"] == track
            obj = [o for o in scenes[frames.index(frame_id)].objects if o.track_id == track][0].box
            from latte.geometry import Box3D

            mine = Box3D(box["center"], box["size"], box["yaw"])
            total += 1
            good += math.dist(mine.center[:2], obj.center[:2]) <= 0.3 and bev_iou(mine, obj) >= 0.7
    assert total == 5 + 3 * 6 and good / total >= 0.85, (good, total)  # track 0 has a keyframe in frame 3 too
    reply = client.post(f"/api/sequences/{seq['id']}/interpolate", json={"track_id": 0, "save": True})
    assert frames[3] not in reply.get_json()["written"] and frames[1] in reply.get_json()["written"]
    assert [b.id for b in store.load(seq["id"], frames[3]).boxes] == ["mine"]
    assert [b.source for b in store.load(seq["id"], frames[1]).boxes if b.track_id == 0] == ["interpolated"]
    for payload, status in (({"track_id": "0"}, 400), ({}, 400), ({"track_id": 0, "save": "yes"}, 400),
                            ({"track_id": 999}, 422)):
        assert client.post(f"/api/sequences/{seq['id']}/interpolate", json=payload).status_code == status, payload


def test_track_through_frames_both_ways(drive, tmp_path):
    """latte track: frame 3's truth carried 4 frames on and 3 frames back, each frame saved; the
    tracks follow their objects both ways."""
    from app.cli import main
    from latte.annotation import BoxAnnotation
    from latte.geometry import bev_iou
    from latte.store import AnnotationStore
    from latte.synthetic import make_drive

    root, _ = drive
    seq = _sequence(root)
    scenes, _ = make_drive(n_frames=DRIVE_FRAMES)
    store = AnnotationStore(tmp_path / "ann")
    store.save(seq.id, seq.frames[3].frame_id, 0, [
        BoxAnnotation(f"o{o.id}", o.box, o.label, track_id=o.track_id, verified=True)
        for o in scenes[3].objects if o.is_object])
    base = ["track", "--data", str(root), "--annotations", str(tmp_path / "ann"), "--sequence", seq.id,
            "--from", seq.frames[3].frame_id]
    assert main(base + ["--frames", "4"]) == 0
    assert main(base + ["--frames", "5", "--backward"]) == 0  # only 3 frames lie before: it stops there
    good = total = 0
    for t in (0, 1, 2, 4, 5, 6, 7):
        saved = store.load(seq.id, seq.frames[t].frame_id)
        assert saved.revision == 1 and saved.boxes, t
        truth = {o.track_id: o for o in scenes[t].objects
                 if o.is_object and np.count_nonzero(scenes[t].point_ids == o.id) >= 30}
        for box in saved.boxes:
            assert box.source == "tracked" and not box.verified
            if box.track_id in truth:
                total += 1
                good += bev_iou(box.box, truth[box.track_id].box) >= 0.5
    assert total >= 40 and good / total >= 0.85, (good, total)
    assert main(["track", "--data", str(root), "--annotations", str(tmp_path / "ann"), "--sequence", seq.id,
                 "--from", "nope"]) == 2


def test_a_truncated_scan_is_a_gap_in_the_poses_not_a_failed_drive(drive, tmp_path):
    """One frame's `.bin` cut short: /poses answered 500 odometry_failed and every later request restarted
    odometry from frame 0.  Now that frame has no pose (the answer says why) and the rest are right."""
    import shutil

    from app import create_app

    root, truth = drive
    copy = tmp_path / "data"
    shutil.copytree(root, copy)
    seq = _sequence(copy)
    bad = seq.frames[3]
    bad.velodyne.write_bytes(bad.velodyne.read_bytes()[:1001])  # not a multiple of 16 bytes
    poses = odometry_poses(seq)
    assert set(poses.gaps) == {bad.frame_id} and "16" in poses.gaps[bad.frame_id]
    assert set(poses.poses) == {r.frame_id for r in seq.frames} - {bad.frame_id}
    last = poses.poses[seq.frames[-1].frame_id]
    assert np.linalg.norm(last[:3, 3] - truth[-1][:3, 3]) <= 0.3  # registration went on past the gap
    client = create_app({"DATA_DIR": str(copy), "ANNOTATIONS_DIR": str(tmp_path / "ann"),
                         "TESTING": True}).test_client()
    deadline = time.monotonic() + 120
    while (reply := client.get(f"/api/sequences/{seq.id}/poses")).status_code == 202:
        assert time.monotonic() < deadline, "odometry never finished"
        time.sleep(0.2)
    body = reply.get_json()
    assert reply.status_code == 200 and list(body["gaps"]) == [bad.frame_id]
    assert cached_poses(tmp_path / "ann" / ".cache", seq).gaps == {bad.frame_id: poses.gaps[bad.frame_id]}
    box = {"id": "a", "label": "Car", "center": [12.0, 1.0, -0.9], "size": [4.0, 1.7, 1.5], "yaw": 0.0,
           "track_id": 1}
    base = f"/api/frames/{seq.id}/{seq.frames[1].frame_id}"
    assert client.put(f"{base}/annotation", json={"revision": 0, "boxes": [box]}).status_code == 200
    done = jobs.result(client, client.post(f"{base}/track_through", json={"frames": 1}))
    assert any("no pose" in n for n in done["notes"])


def test_a_failed_odometry_stays_failed_until_the_data_changes(drive, tmp_path):
    import shutil

    from latte.tracking.poses import PoseJobs

    root, _ = drive
    copy = tmp_path / "data"
    shutil.copytree(root, copy)
    seq = _sequence(copy)
    for ref in seq.frames:  # no scan can be read at all
        ref.velodyne.write_bytes(b"\0" * 17)
    jobs = PoseJobs(tmp_path / "cache")
    assert jobs.get(seq) == (0, len(seq.frames))
    deadline = time.monotonic() + 60
    while jobs.failure(seq) is None:
        assert time.monotonic() < deadline
        time.sleep(0.05)
    for _ in range(3):  # said each time, never started again
        with pytest.raises(RuntimeError, match="odometry failed"):
            jobs.get(seq)
        assert seq.id not in jobs.progress
    seq.frames[0].velodyne.write_bytes(b"\0" * 32)  # the data changed: computed again
    assert isinstance(jobs.get(seq), tuple)
