"""The static world of a drive labelled once: voxel keys, stretches, painted world labels kept per 5 cm
voxel (saved in revisions, 409 on a stale one), and on the real raw drive one stroke on the aggregated
road labelling that road in every scan that sees it, a box's points keeping the box's label."""

from __future__ import annotations

import base64
import time

import numpy as np
import pytest

from latte.annotation import BoxAnnotation
from latte.dataset import Dataset
from latte.exchange import export_sequence
from latte.geometry import Box3D
from latte.point_labels import from_label_file
from latte.store import AnnotationStore, ConflictError
from latte.world import FINE, Scan, aggregate, anchored, pack, static_points, stretches, unpack, voxel_indices
from latte.world_labels import WorldLabels, WorldLabelStore, pose_shift

SIDEWALK, CAR = 48, 10


def _pose(x: float, yaw: float = 0.0) -> np.ndarray:
    pose = np.eye(4)
    pose[:2, :2] = [[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]
    pose[0, 3] = x
    return pose


def _wall_scan(frame_id: str, pose: np.ndarray, boxes=()) -> Scan:
    """A flat road and a wall at world x = 10, seen from ``pose``."""
    rng = np.random.default_rng(len(frame_id) + int(pose[0, 3] * 10))
    road = np.column_stack([rng.uniform(-5, 15, 4000), rng.uniform(-4, 4, 4000), np.full(4000, -1.7)])
    wall = np.column_stack([np.full(2000, 10.0), rng.uniform(-4, 4, 2000), rng.uniform(-1.7, 1.0, 2000)])
    world = np.vstack([road, wall])
    to_scan = np.linalg.inv(pose)
    xyz = world @ to_scan[:3, :3].T + to_scan[:3, 3]
    points = np.column_stack([xyz, np.full(len(xyz), 0.5)]).astype(np.float32)
    ground = np.r_[np.ones(4000, bool), np.zeros(2000, bool)]
    return Scan(frame_id, points, ground, tuple(boxes), pose)


def test_voxel_keys_round_trip_and_refuse_what_they_cannot_hold():
    ijk = np.array([[0, 0, 0], [-1, 5, -7], [(1 << 20) - 1, -(1 << 20), 3]])
    assert np.array_equal(unpack(pack(ijk)), ijk)
    assert np.array_equal(voxel_indices(np.array([[0.049, -0.001, 0.051]])), [[0, -1, 1]])
    with pytest.raises(ValueError, match="km from the world's origin"):
        voxel_indices(np.array([[1e6, 0.0, 0.0]]))


def test_the_drive_is_cut_into_stretches_by_distance_and_frames():
    poses = {f"{k:03d}": _pose(k * 3.0) for k in range(40)}  # 3 m a frame: a new stretch past 40 m
    parts = stretches(sorted(poses) + ["no_pose"], poses)
    assert [len(p) for p in parts] == [14, 14, 12]
    assert "no_pose" not in sum(parts, ())
    still = {f"{k:03d}": _pose(0.0) for k in range(130)}  # standing still: cut by frames
    assert [len(p) for p in stretches(sorted(still), still)] == [60, 60, 10]


def test_a_box_s_points_and_far_points_are_not_part_of_the_world():
    scan = _wall_scan("a", _pose(0.0))
    box = BoxAnnotation(id="b", box=Box3D((10.0, 0.0, -0.3), (1.0, 2.0, 3.0), 0.0), label="Car")
    keep = static_points(scan.points, [box])
    xyz = scan.points[:, :3]
    inside = box.box.contains(xyz.astype(np.float64))
    assert inside.sum() > 100 and not keep[inside].any() and keep[~inside].all()
    far = np.array([[45.0, 0.0, 0.0, 0.0]], np.float32)
    assert not static_points(far, []).any()


def test_painting_the_aggregated_wall_labels_it_in_every_scan_and_keeps_other_stretches():
    scans = [_wall_scan(f"{k}", _pose(k * 1.5, 0.05 * k)) for k in range(4)]
    world = aggregate(scans)
    assert world.factor == 2 and abs(world.voxel - 2 * FINE) < 1e-12
    # each fine voxel belongs to the display point it lies in
    assert np.array_equal(unpack(world.keys) // world.factor,
                          np.floor(world.points[world.owner] / world.voxel).astype(np.int64))
    wall = np.nonzero(~world.ground & (np.abs(world.points[:, 0] - 10.0) < 0.2))[0]
    elsewhere = WorldLabels(np.array([pack(np.array([[-999, 0, 0]]))[0]]), np.array([70]), np.array([0]))
    painted = elsewhere.painted_on(world, wall, np.full(len(wall), 50), np.zeros(len(wall)))
    assert 70 in painted.semantic  # another stretch's voxel is kept
    for scan in scans:
        semantic, _, held = painted.of_scan(scan.points, scan.pose)
        assert held[4000:].mean() > 0.99 and (semantic[4000:][held[4000:]] == 50).all()
        assert not held[:4000].any()  # the road was not painted
    sem, _, shown = painted.of_cloud(world)
    assert np.array_equal(np.nonzero(shown)[0], wall) and (sem[wall] == 50).all()
    erased = painted.painted_on(world, wall[:10], np.full(10, 50), np.zeros(10))  # the rest unpainted
    assert len(erased) < len(painted) and 70 in erased.semantic
    _, _, shown = erased.of_cloud(world)
    assert shown.sum() == 10


def test_world_labels_are_saved_in_revisions_and_a_stale_save_writes_nothing(tmp_path):
    store = WorldLabelStore(tmp_path)
    first = WorldLabels(np.array([1, 5, 9]), np.array([40, 40, 50]), np.array([0, 0, 0]))
    assert store.load("drive").revision == 0
    saved = store.save("drive", 0, first)
    assert saved.revision == 1 and store.revisions("drive") == [1]
    with pytest.raises(ConflictError):
        store.save("drive", 0, WorldLabels.empty())
    store.save("drive", 1, WorldLabels.empty())
    assert store.revisions("drive") == [1, 2] and len(store.load("drive")) == 0
    assert np.array_equal(WorldLabelStore(tmp_path).load("drive", 1).semantic, [40, 40, 50])  # kept
    with pytest.raises(ValueError, match="sorted and unique"):
        WorldLabels(np.array([5, 1]), np.array([0, 0]), np.array([0, 0]))
    poses = {"a": _pose(0.0), "b": _pose(2.0, 0.01)}
    store.save("drive", 2, first, poses)
    back = WorldLabelStore(tmp_path).load("drive")
    assert back.revision == 3 and set(back.poses) == {"a", "b"} and np.allclose(back.poses["b"], poses["b"])
    assert pose_shift(back.poses, poses) == pytest.approx(0.0, abs=1e-9)
    assert pose_shift(back.poses, {"b": _pose(2.1, 0.01)}) == pytest.approx(0.1)  # recomputed 10 cm aside
    assert pose_shift(back.poses, {"c": _pose(0.0)}) is None and pose_shift(None, poses) is None


def _u16(text):
    return np.frombuffer(base64.b64decode(text), dtype="<u2")


def _world(client, seq, frame):
    for _ in range(120):  # the odometry runs in the background first
        response = client.get(f"/api/frames/{seq}/{frame}/world")
        if response.status_code != 503:
            assert response.status_code == 200, response.get_json()
            return response.get_json()
        time.sleep(0.5)
    raise AssertionError("the poses were never computed")


def test_one_stroke_on_the_aggregated_road_labels_it_in_every_scan_of_the_real_drive(kitti_data, tmp_path):
    from http_client import HttpClient

    from app import create_app

    raw = kitti_data / "kitti" / "raw"
    annotations = tmp_path / "annotations"
    client = HttpClient(create_app({"DATA_DIR": str(raw), "ANNOTATIONS_DIR": str(annotations), "TESTING": True}))
    try:
        seq = client.get("/api/sequences").get_json()["sequences"][0]
        frames = seq["frames"]
        # a box (a car parked on the patch painted below) saved in one scan first: its points stay the box's
        box = {"id": "parked", "center": [9.0, 1.0, -1.0], "size": [3.0, 1.6, 1.4], "yaw": 0.0, "label": "Car",
               "verified": True}
        saved = client.put(f"/api/frames/{seq['id']}/{frames[5]}/annotation", json={"revision": 0, "boxes": [box]})
        assert saved.status_code == 200, saved.get_json()

        world = _world(client, seq["id"], frames[0])
        assert world["stretch"]["frames"] == frames and world["revision"] == 0
        points = np.frombuffer(base64.b64decode(world["points"]), dtype="<f4").reshape(-1, 4)
        ground = np.frombuffer(base64.b64decode(world["ground"]), dtype=np.uint8).astype(bool)
        assert 50_000 < len(points) <= 150_000 and len(ground) == len(points) and world["stretch"]["voxel"] > 0.1
        assert (_u16(world["first_pass"]["semantic"])[ground] == 40).all()
        # the stroke: the road within 3 m of a spot 9 m ahead of the first frame's sensor
        centre = np.array([9.0, 0.0])
        stroke = np.nonzero(ground & (np.linalg.norm(points[:, :2] - centre, axis=1) < 3.0))[0]
        assert len(stroke) > 500
        level = float(np.median(points[stroke, 2]))  # the road's height there, in the first frame's coordinates
        painted = {"indices": base64.b64encode(stroke.astype("<i4").tobytes()).decode(),
                   "semantic": base64.b64encode(np.full(len(stroke), SIDEWALK, "<u2").tobytes()).decode(),
                   "instance": base64.b64encode(np.zeros(len(stroke), "<u2").tobytes()).decode()}
        body = {"frame": frames[0], "token": world["token"], "revision": 0, "painted": painted}
        answer = client.put(f"/api/sequences/{seq['id']}/world", json=body)
        assert answer.status_code == 200, answer.get_json()
        assert answer.get_json()["revision"] == 1 and answer.get_json()["voxels"] >= len(stroke)
        stale = client.put(f"/api/sequences/{seq['id']}/world", json=body)  # revision 0 again
        assert stale.status_code == 409
        again = _world(client, seq["id"], frames[12])  # the same stretch, seen from another frame
        assert again["revision"] == 1 and len(_u16(again["painted"]["semantic"])) == len(stroke)

        poses = {f: np.array(v).reshape(4, 4) for f, v in client.get(f"/api/sequences/{seq['id']}/poses")
                 .get_json()["poses"].items()}
        dataset = Dataset.discover(raw)
        from latte.frame import read_frame

        to_first = np.linalg.inv(poses[frames[0]])
        for k, frame in enumerate(frames):
            labels = client.post(f"/api/frames/{seq['id']}/{frame}/point_labels", json={}).get_json()
            semantic = _u16(labels["first_pass"]["semantic"])
            scan = read_frame(dataset.frame(seq["id"], frame).velodyne)
            move = to_first @ poses[frame]  # this scan's points in the first frame's coordinates
            xyz = scan.points[:, :3].astype(np.float64) @ move[:3, :3].T + move[:3, 3]
            near = np.linalg.norm(xyz[:, :2] - centre, axis=1)
            road = (near < 2.7) & (np.abs(xyz[:, 2] - level) < 0.1)  # the road inside the stroke (by over a voxel)
            in_box = Box3D((9.0, 1.0, -1.0), (3.0, 1.6, 1.4), 0.0).contains(scan.points[:, :3].astype(np.float64))
            if k == 5:
                assert in_box.sum() > 20 and not (semantic[in_box] == SIDEWALK).any()
                road &= ~in_box
            assert road.sum() > 300, frame
            assert (semantic[road] == SIDEWALK).mean() >= 0.95, frame
            assert not (semantic[near > 3.3] == SIDEWALK).any(), frame  # nothing away from the stroke

        store = AnnotationStore(annotations)
        files = export_sequence(dataset, store, seq["id"], "semantickitti").files
        exported, _ = from_label_file(files[f"labels/{frames[5]}.label"],
                                      len(read_frame(dataset.frame(seq["id"], frames[5]).velodyne).points))
        served = _u16(client.post(f"/api/frames/{seq['id']}/{frames[5]}/point_labels", json={})
                      .get_json()["first_pass"]["semantic"])
        assert np.array_equal(exported, served) and (exported == SIDEWALK).sum() > 300
    finally:
        client.close()


def test_bad_world_requests_are_refused_and_change_nothing(client, kitti_object, tmp_path):
    from synthetic_data import SYN_SEQ

    from app import create_app

    frame = client.get("/api/sequences").get_json()["sequences"][0]["frames"][0]
    world = _world(client, SYN_SEQ, frame)
    empty = {"indices": "", "semantic": "", "instance": ""}
    good = {"frame": frame, "token": world["token"], "revision": 0, "painted": empty}
    for body, status in (({**good, "token": "stale"}, 409), ({**good, "revision": -1}, 400),
                         ({**good, "voxel": 0.07}, 400), ({k: v for k, v in good.items() if k != "token"}, 400),
                         ({**good, "painted": {"indices": "AAAAAA==", "semantic": "", "instance": ""}}, 400),
                         ({**good, "frame": "nope"}, 404)):
        answer = client.put(f"/api/sequences/{SYN_SEQ}/world", json=body)
        assert answer.status_code == status, (body, answer.get_json())
    for voxel in ("0.25", "0.12", "1e400", "nan"):
        assert client.get(f"/api/frames/{SYN_SEQ}/{frame}/world?voxel={voxel}").status_code == 400, voxel
    assert client.put("/api/sequences/nope/world", json=good).status_code == 404
    many = base64.b64encode(np.zeros(800_000, "<i4").tobytes()).decode()  # 4 MB: over a frame save's 2 MiB
    big = {**good, "painted": {"indices": many, "semantic": "", "instance": ""}}
    answer = client.put(f"/api/sequences/{SYN_SEQ}/world", json=big)
    assert answer.status_code == 400 and "one of each" in answer.get_json()["detail"]  # read, then refused
    assert client.get(f"/api/frames/{SYN_SEQ}/nope/world").status_code == 404
    assert _world(client, SYN_SEQ, frame)["revision"] == 0  # nothing was saved
    frames_app = create_app({"DATA_DIR": str(kitti_object), "ANNOTATIONS_DIR": str(tmp_path / "a"), "TESTING": True})
    listing = frames_app.test_client().get("/api/sequences").get_json()["sequences"][0]
    answer = frames_app.test_client().get(f"/api/frames/{listing['id']}/{listing['frames'][0]}/world")
    assert answer.status_code == 422 and answer.get_json()["error"] == "not_a_sequence"


def test_a_save_keeps_the_voxels_of_points_it_did_not_change_and_far_poses_are_anchored():
    scans = [_wall_scan(f"{k}", _pose(k * 1.5)) for k in range(3)]
    fine = aggregate(scans, 2)  # 10 cm
    wall = np.nonzero(~fine.ground & (np.abs(fine.points[:, 0] - 10.0) < 0.2))[0]
    half = wall[: len(wall) // 2]
    painted = WorldLabels.empty().painted_on(fine, half, np.full(len(half), 50), np.zeros(len(half)))
    coarse = aggregate(scans, 4)  # the same stretch at 20 cm: some points hold painted and unpainted voxels
    sem, ins, held = painted.of_cloud(coarse)
    shown = np.nonzero(held)[0]
    again = painted.painted_on(coarse, shown, sem[shown], ins[shown])  # saved as served: nothing changes
    assert np.array_equal(again.keys, painted.keys) and np.array_equal(again.semantic, painted.semantic)
    changed = again.painted_on(coarse, shown[:1], np.array([70]), np.array([0]))  # one point relabelled
    owned = coarse.keys[coarse.owner == shown[0]]
    assert set(changed.keys.tolist()) == set(owned.tolist())  # that point's voxels, all; the others unpainted
    assert set(changed.semantic.tolist()) == {70}

    far = np.eye(4)
    far[:3, 3] = (613_000.0, 4_100_000.0, 110.0)  # where OXTS poses lie: Mercator metres
    moved = [Scan(s.frame_id, s.points, s.ground, (), far @ s.pose) for s in scans]
    with pytest.raises(ValueError, match="km from the world's origin"):
        aggregate(moved)
    poses = anchored({s.frame_id: s.pose for s in moved}, [s.frame_id for s in moved])
    world = aggregate([Scan(s.frame_id, s.points, s.ground, (), poses[s.frame_id]) for s in moved])
    assert np.array_equal(world.keys, aggregate(scans).keys)  # the first scan's frame is the origin


def test_labels_painted_with_other_poses_are_said_so(client, app):
    from synthetic_data import SYN_SEQ

    frame = client.get("/api/sequences").get_json()["sequences"][0]["frames"][0]
    world = _world(client, SYN_SEQ, frame)
    painted = {"indices": base64.b64encode(np.arange(50, dtype="<i4").tobytes()).decode(),
               "semantic": base64.b64encode(np.full(50, SIDEWALK, "<u2").tobytes()).decode(),
               "instance": base64.b64encode(np.zeros(50, "<u2").tobytes()).decode()}
    body = {"frame": frame, "token": world["token"], "revision": 0, "painted": painted}
    assert client.put(f"/api/sequences/{SYN_SEQ}/world", json=body).status_code == 200
    assert _world(client, SYN_SEQ, frame)["warning"] is None  # painted with the poses it has
    store = app.extensions["latte"].world_labels
    saved = store.load(SYN_SEQ)
    moved = {f: pose @ _pose(0.3) for f, pose in saved.poses.items()}  # as if the odometry had come out otherwise
    store.save(SYN_SEQ, saved.revision, saved, moved)
    assert "painted with other poses" in _world(client, SYN_SEQ, frame)["warning"]
