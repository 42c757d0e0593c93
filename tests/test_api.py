import json

import jobs
import numpy as np
import pytest
import wire
from synthetic_data import SYN_SEQ

FRAME = "0000000000"
BASE = f"/api/frames/{SYN_SEQ}/{FRAME}"


def _truth(root, frame=FRAME):
    drive = root / "2000_01_01" / SYN_SEQ
    return json.loads((drive / "truth" / f"{frame}.json").read_text())["objects"]


def test_sequences_lists_the_recording(client):
    data = client.get("/api/sequences").get_json()
    [seq] = data["sequences"]
    assert seq["id"] == SYN_SEQ and seq["layout"] == "kitti_raw"
    assert seq["frames"] == ["0000000000", "0000000001", "0000000002"]
    assert seq["has_images"] and seq["has_calibration"] and seq["revisions"] == {}


def test_points_are_the_file_bytes(client, synthetic_root):
    r = client.get(f"{BASE}/points")
    assert r.status_code == 200 and r.mimetype == "application/octet-stream"
    raw = (synthetic_root / "2000_01_01" / SYN_SEQ / "velodyne_points" / "data" / f"{FRAME}.bin").read_bytes()
    assert r.data == raw
    assert int(r.headers["X-Point-Count"]) == len(raw) // 16


def test_ground_mask_matches_points(client):
    n = int(client.get(f"{BASE}/points").headers["X-Point-Count"])
    mask = np.frombuffer(client.get(f"{BASE}/ground").data, dtype=np.uint8)
    assert len(mask) == n and set(np.unique(mask)) == {0, 1}
    assert 0.3 < mask.mean() < 0.9


def test_image_route(client):
    r = client.get(f"{BASE}/image")
    assert r.status_code == 200 and r.mimetype == "image/png" and r.data[:4] == b"\x89PNG"
    r.close()


def test_oneclick_on_a_car_matches_its_truth(client, synthetic_root):
    from latte.geometry import Box3D, bev_iou

    points = np.frombuffer(client.get(f"{BASE}/points").data, dtype="<f4").reshape(-1, 4)
    ground = np.frombuffer(client.get(f"{BASE}/ground").data, dtype=np.uint8).astype(bool)
    ids = np.load(synthetic_root / "2000_01_01" / SYN_SEQ / "truth" / f"{FRAME}_point_ids.npy")
    cars = [o for o in _truth(synthetic_root) if o["label"] == "Car"]
    car = max(cars, key=lambda o: np.count_nonzero(ids == o["id"]))
    assert np.count_nonzero(ids == car["id"]) > 200
    mine = np.flatnonzero((ids == car["id"]) & ~ground)
    r = client.post(f"{BASE}/oneclick", json={"point": points[mine[len(mine) // 2], :3].tolist()})
    assert r.status_code == 200, r.get_json()
    body = r.get_json()
    box = Box3D(body["box"]["center"], body["box"]["size"], body["box"]["yaw"])
    truth = Box3D(car["center"], car["size"], car["yaw"])
    assert bev_iou(box, truth) > 0.7
    # The clicked point lies in the car's camera mask: the camera proposes its class.
    assert body["box"]["source"] == "fusion" and body["box"]["label"] == body["label"] == "Car"
    assert body["box"]["verified"] is False
    assert "point_indices" not in body and body["point_count"] > 20  # the page only counts them
    point = points[mine[len(mine) // 2], :3]
    again = client.post(f"{BASE}/oneclick", json={"point": point.tolist(), "indices": True}).get_json()
    assert len(wire.ids(again["point_indices"])) == again["point_count"] == body["point_count"]
    assert set(wire.ids(again["point_indices"]).tolist()) <= set(np.flatnonzero(ids == car["id"]).tolist())
    assert client.post(f"{BASE}/oneclick", json={"point": point.tolist(), "indices": "yes"}).status_code == 400


def test_the_vehicles_the_page_has_tell_one_click_the_traffic_s_way():
    """Of the frame's boxes sent with a click, the vehicles the annotator made or verified, and the
    proposals scored 0.5 or more, are one-click's neighbours; unsure proposals, unchecked tracked
    boxes, people, boxes with a score that is no number and a box holding the clicked point are not."""
    from app.api.frame_data import known_vehicles
    from latte.annotation import parse_boxes

    def box(i, x, label="Car", source="manual", verified=False, score=None):
        attributes = {} if score is None else {"score": score}
        return {"id": f"b{i}", "center": [x, 4.0, -0.9], "size": [4.0, 1.7, 1.5], "yaw": 0.1, "label": label,
                "source": source, "verified": verified, "attributes": attributes}

    boxes = parse_boxes([box(0, 10.0), box(1, 20.0, "Pedestrian"), box(2, 30.0, source="auto", score=0.3),
                         box(3, 40.0, source="auto", score=0.8), box(4, 50.0, source="auto", score=0.3, verified=True),
                         box(5, 60.0, source="auto", score="high"), box(6, 70.0, "Truck"),
                         box(7, 80.0, source="tracked", score=0.9), box(8, 90.0, source="oneclick"),
                         box(9, 100.0, source="interpolated", verified=True)])
    known = known_vehicles(boxes, [70.5, 4.2, -0.5])
    assert [b.center[0] for b in known] == [10.0, 40.0, 50.0, 90.0, 100.0]


def test_oneclick_on_empty_space_is_422(client):
    r = client.post(f"{BASE}/oneclick", json={"point": [0.0, 0.0, 40.0]})
    assert r.status_code == 422 and r.get_json()["error"] == "no_object"


@pytest.mark.parametrize(
    "body, content_type, message",
    [
        ("{not json", "application/json", "malformed JSON"),
        ('{"point": [NaN, 0, 0]}', "application/json", "NaN"),
        ('{"point": [1, 2]}', "application/json", "list of 3"),
        ('{"point": [1, "a", 2]}', "application/json", "finite numbers"),
        ('{"dot": [1, 2, 3]}', "application/json", "missing field 'point'"),
        ("[1, 2, 3]", "application/json", "JSON object"),
        ('{"point": [1, 2, 3]}', "text/plain", "Content-Type"),
        ('{"point": [1, 2, 3], "label": "Spaceship"}', "application/json", "not one of"),
    ],
)
def test_bad_oneclick_requests_are_400(client, body, content_type, message):
    r = client.post(f"{BASE}/oneclick", data=body, content_type=content_type)
    assert r.status_code == 400
    assert message in r.get_json()["detail"]


@pytest.mark.parametrize("url", [
    f"/api/frames/nope/{FRAME}/points",
    f"/api/frames/{SYN_SEQ}/9999999999/points",
    f"/api/frames/{SYN_SEQ}/..%2F..%2Fetc/points",
    f"/api/frames/{SYN_SEQ}/9999999999/annotation",
])
def test_unknown_ids_are_404_json(client, url):
    r = client.get(url)
    assert r.status_code == 404 and r.is_json and r.get_json()["error"] == "not_found"


def test_oversized_body_is_413(client):
    r = client.put(f"{BASE}/annotation", data=b"{" + b" " * (3 * 1024 * 1024) + b"}", content_type="application/json")
    assert r.status_code == 413 and r.is_json


def test_annotation_round_trip_and_conflict(client, tmp_path):
    assert client.get(f"{BASE}/annotation").get_json()["revision"] == 0
    box = {"id": "b1", "track_id": 1, "label": "Car", "center": [10, 2, -0.9], "size": [4, 1.7, 1.5],
           "yaw": 0.1, "source": "oneclick", "verified": True, "attributes": {}}
    r = client.put(f"{BASE}/annotation", json={"revision": 0, "boxes": [box]})
    assert r.status_code == 200 and r.get_json()["revision"] == 1
    got = client.get(f"{BASE}/annotation").get_json()
    assert got["boxes"] == [box] and got["revision"] == 1
    stale = client.put(f"{BASE}/annotation", json={"revision": 0, "boxes": []})
    assert stale.status_code == 409 and stale.get_json()["revision"] == 1
    assert client.get(f"{BASE}/annotation").get_json()["boxes"] == [box]  # the stale save changed nothing
    revisions = client.get("/api/sequences").get_json()["sequences"][0]["revisions"]
    assert revisions == {FRAME: 1}


@pytest.mark.parametrize("payload, message", [
    ({"boxes": []}, "missing field 'revision'"),
    ({"revision": "1", "boxes": []}, "revision must be"),
    ({"revision": 0, "boxes": {}}, "boxes must be a list"),
    ({"revision": 0, "boxes": [{"id": "x", "center": [0, 0, 0], "size": [1, 1, 0], "yaw": 0}]}, "size must be over"),
    ({"revision": 0, "boxes": [{"id": "x", "center": [0, 0, 0], "size": [700, 700, 2], "yaw": 0}]}, "at most 30 m"),
    ({"revision": 0, "boxes": [{"id": "x", "center": [1e308, 0, 0], "size": [4, 2, 2], "yaw": 0}]}, "within 500 m"),
])
def test_bad_saves_change_nothing(client, payload, message):
    r = client.put(f"{BASE}/annotation", json=payload)
    assert r.status_code == 400 and message in r.get_json()["detail"]
    assert client.get(f"{BASE}/annotation").get_json()["revision"] == 0


def test_truncated_scan_is_a_clear_error_not_a_crash(tmp_path):
    from app import create_app

    drive = tmp_path / "data" / "d_sync" / "velodyne_points" / "data"
    drive.mkdir(parents=True)
    (drive / "000000.bin").write_bytes(b"\0" * 20)
    np.zeros((50, 4), "<f4").tofile(drive / "000001.bin")
    client = create_app({"DATA_DIR": str(tmp_path / "data"), "ANNOTATIONS_DIR": str(tmp_path / "a")}).test_client()
    r = client.get("/api/frames/d_sync/000000/points")
    assert r.status_code == 422 and "not a multiple of 16" in r.get_json()["detail"]
    assert client.get("/api/frames/d_sync/000001/points").status_code == 200  # the rest still works
    assert client.get("/api/frames/d_sync/000001/image").status_code == 404  # no camera in this recording


def test_index_page_is_served(client):
    r = client.get("/")
    assert r.status_code == 200 and b"latte" in r.data


def test_propagate_route_tracks_saved_boxes(client, synthetic_root):
    truth = [o for o in _truth(synthetic_root) if o["label"] in ("Car", "Van", "Truck", "Pedestrian", "Cyclist")]
    boxes = [{"id": f"o{o['id']}", "label": o["label"], "center": o["center"], "size": o["size"], "yaw": o["yaw"]}
             for o in truth]
    assert client.put(f"{BASE}/annotation", json={"revision": 0, "boxes": boxes}).status_code == 200
    r = client.post(f"{BASE}/propagate", json={"to_frame": "0000000001"})
    assert r.status_code == 200, r.get_json()
    body = r.get_json()
    saved = client.get(f"{BASE}/annotation").get_json()
    assert saved["revision"] == 1  # the question wrote nothing
    # Saved without track ids in a sequence, each box got a track of its own at the save.
    given = {b["id"]: b["track_id"] for b in saved["boxes"]}
    assert sorted(given.values()) == list(range(len(boxes))) and body["source_track_ids"] == {}
    assert sorted(b["track_id"] for b in body["boxes"]) == sorted(given.values())
    assert all(b["source"] == "tracked" and not b["verified"] for b in body["boxes"])
    assert body["refound"] + body["predicted"] + len(body["hidden"]) == len(boxes) and body["new"] == 0
    later = {o["id"]: o for o in _truth(synthetic_root, "0000000001")}
    object_of = {t: int(box_id[1:]) for box_id, t in given.items()}
    refound = [b for b in body["boxes"] if not b["attributes"]["predicted"]]
    assert len(refound) == body["refound"] >= len(boxes) - 2
    for b in refound:  # each re-found box is its own object, one frame on
        assert np.hypot(*np.subtract(b["center"][:2], later[object_of[b["track_id"]]]["center"][:2])) < 0.5
    # Nothing was written into the target frame: the annotator checks and saves.
    assert client.get(f"/api/frames/{SYN_SEQ}/0000000001/annotation").get_json()["revision"] == 0


def test_propagate_can_propose_the_objects_that_entered(client, synthetic_root):
    truth = [o for o in _truth(synthetic_root) if o["label"] in ("Car", "Van", "Truck", "Pedestrian", "Cyclist")]
    later = {o["id"]: o for o in _truth(synthetic_root, "0000000001")}
    ids = np.load(synthetic_root / "2000_01_01" / SYN_SEQ / "truth" / "0000000001_point_ids.npy")
    left_out = max((o for o in truth if o["label"] == "Car"), key=lambda o: np.count_nonzero(ids == o["id"]))
    boxes = [{"id": f"o{o['id']}", "label": o["label"], "center": o["center"], "size": o["size"], "yaw": o["yaw"]}
             for o in truth if o is not left_out]
    assert client.put(f"{BASE}/annotation", json={"revision": 0, "boxes": boxes}).status_code == 200
    body = client.post(f"{BASE}/propagate", json={"to_frame": "0000000001", "propose_new": True}).get_json()
    new = [b for b in body["boxes"] if b["attributes"].get("new")]
    assert body["new"] == len(new) >= 1
    target = later[left_out["id"]]["center"]
    [found] = [b for b in new if np.hypot(*np.subtract(b["center"][:2], target[:2])) < 0.5]
    assert found["source"] == "auto" and not found["verified"] and found["label"] == "Car"
    assert found["track_id"] not in {b["track_id"] for b in body["boxes"] if b is not found}
    assert 0 <= found["attributes"]["score"] <= 1
    assert client.get(f"/api/frames/{SYN_SEQ}/0000000001/annotation").get_json()["revision"] == 0


@pytest.mark.parametrize("payload, status", [({}, 400), ({"to_frame": 3}, 400), ({"to_frame": "nope"}, 404),
                                             ({"to_frame": FRAME}, 400),
                                             ({"to_frame": "0000000001", "propose_new": "yes"}, 400)])
def test_bad_propagate_requests(client, payload, status):
    assert client.post(f"{BASE}/propagate", json=payload).status_code == status


def test_concurrent_requests_load_a_frame_once(app):
    import threading

    cache = app.extensions["latte"].frames
    ref = app.extensions["latte"].dataset.frame(SYN_SEQ, "0000000002")
    results = []
    threads = [threading.Thread(target=lambda: results.append(cache.get(ref))) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert cache.loads == 1 and all(r is results[0] for r in results)


def test_frame_cache_keeps_the_most_recent(synthetic_root):
    from app.frames import FrameCache
    from latte.dataset import Dataset

    seq = Dataset.discover(synthetic_root).sequence(SYN_SEQ)
    cache = FrameCache(capacity=2)
    for ref in seq.frames:  # three frames through a cache of two
        cache.get(ref)
    cache.get(seq.frames[2])
    assert cache.loads == 3
    cache.get(seq.frames[0])  # evicted, loaded again
    assert cache.loads == 4


def test_a_frame_is_made_ready_in_the_background_the_newest_first(synthetic_root, caplog):
    """warm_later runs the cache's warm off the request thread, one frame at a time; of the frames
    asked for while one is being made ready only the newest is made ready next, and a failure is
    logged, never raised into a request."""
    import threading

    from app.frames import FrameCache
    from latte.dataset import Dataset

    seq = Dataset.discover(synthetic_root).sequence(SYN_SEQ)
    started, release, done = threading.Event(), threading.Event(), threading.Event()
    warmed = []

    def warm(served):
        warmed.append(served.ref.frame_id)
        if len(warmed) == 1:
            started.set()
            release.wait(30)
        if served.ref.frame_id == seq.frames[1].frame_id:
            raise RuntimeError("no index today")
        done.set()

    cache = FrameCache(capacity=3, warm=warm)
    frames = [cache.get(ref) for ref in seq.frames]
    cache.warm_later(frames[0])
    assert started.wait(30)
    cache.warm_later(frames[1])  # overtaken by frame 2 before its turn
    cache.warm_later(frames[2])
    release.set()
    assert done.wait(30)
    assert warmed == [seq.frames[0].frame_id, seq.frames[2].frame_id]
    cache.warm_later(frames[1])
    for _ in range(300):  # the worker ends its turn; the failure is logged
        if "no index today" in caplog.text:
            break
        threading.Event().wait(0.1)
    assert "making" in caplog.text and "no index today" in caplog.text


def test_proposals_are_computed_once_a_frame_masks_and_settings(synthetic_root):
    from app.frames import serve_frame
    from latte.dataset import Dataset
    from latte.proposals.config import ProposalConfig

    served = serve_frame(Dataset.discover(synthetic_root).sequence(SYN_SEQ).frames[0])
    config, other, masks = ProposalConfig(), ProposalConfig(), object()
    calls = []

    def compute(tag):
        return lambda: calls.append(tag) or [tag]

    assert served.proposals(None, config, compute("points")) == ["points"]
    assert served.proposals(None, config, compute("again")) == ["points"]  # kept
    assert served.proposals(masks, config, compute("masks")) == ["masks"]  # the camera's masks came
    assert served.proposals(masks, other, compute("other")) == ["other"]  # other settings
    assert served.proposals(None, config, compute("again")) == ["points"]  # the points' own are still kept
    assert len(served._proposals) == 2  # one set per fusion: those of the settings before are let go
    assert calls == ["points", "masks", "other"]


def test_segmentation_from_the_recordings_masks(client, synthetic_root):
    r = client.post(f"{BASE}/segmentation", json={})
    assert r.status_code == 200
    body = r.get_json()
    n = int(client.get(f"{BASE}/points").headers["X-Point-Count"])
    ids = wire.ids(body["point_instances"])
    assert len(ids) == n and ids.max() == len(body["instances"]) - 1
    assert {i["label"] for i in body["instances"]} <= {"Car", "Truck", "Pedestrian", "Cyclist"}
    image = client.get(body["masked_image_url"])
    assert image.status_code == 200 and image.data[:4] == b"\x89PNG"


def test_label_route_votes_and_crops(client, synthetic_root):
    ids = np.load(synthetic_root / "2000_01_01" / SYN_SEQ / "truth" / f"{FRAME}_point_ids.npy")
    cars = [o for o in _truth(synthetic_root) if o["label"] == "Car"]
    car = max(cars, key=lambda o: np.count_nonzero(ids == o["id"]))
    box = {"id": "c", "center": car["center"], "size": car["size"], "yaw": car["yaw"]}
    body = client.post(f"{BASE}/label", json={"box": box}).get_json()
    assert body["label"] == "Car" and body["score"] > 0.5 and body["source"] == "masks" and body["in_fov"]
    assert body["crop_url"].startswith("data:image/jpeg;base64,")
    behind = {"id": "b", "center": [-20.0, 0.0, -1.0], "size": [4, 2, 1.5], "yaw": 0.0}
    body = client.post(f"{BASE}/label", json={"box": behind}).get_json()
    assert body == {"label": None, "score": 0.0, "source": None, "in_fov": False, "votes": 0, "crop_url": None}
    assert client.post(f"{BASE}/label", json={"box": {"id": "x"}}).status_code == 400


def test_fusion_without_masks_is_503(tmp_path):
    from app import create_app
    from latte.synthetic import make_sequence, write_raw_sequence

    drive = write_raw_sequence(make_sequence(seed=2, n_frames=1), tmp_path / "d")
    for f in (drive / "instances").glob("*.json"):
        f.unlink()
    client = create_app({"DATA_DIR": str(tmp_path / "d"), "ANNOTATIONS_DIR": str(tmp_path / "a")}).test_client()
    r = client.post(f"/api/frames/{drive.name}/0000000000/segmentation", json={})
    detail = r.get_json()["detail"]
    assert r.status_code == 503 and "no instance masks" in detail and "--maskrcnn-weights" in detail
    assert client.get(f"/api/frames/{drive.name}/0000000000/points").status_code == 200  # the rest works


def test_the_page_preloads_every_module_it_imports(app, client):
    from pathlib import Path

    app.config["PAGE_BUNDLE"] = False
    html = client.get("/").get_data(as_text=True)
    static = Path(__file__).resolve().parents[1] / "app" / "static"
    for module in (static / "js").rglob("*.js"):
        assert f'<link rel="modulepreload" href="/static/{module.relative_to(static).as_posix()}">' in html, module
    assert '<link rel="modulepreload" href="/vendor/three/three.core.js">' in html


def test_the_page_is_served_bundled_only_while_the_bundle_is_fresh(app, client, tmp_path, monkeypatch):
    import os

    from app.api import page

    (tmp_path / "js").mkdir()
    (tmp_path / "build").mkdir()
    (tmp_path / "js" / "main.js").write_text("export {};")
    (tmp_path / "build" / "page.js").write_text("/* built */")
    monkeypatch.setattr(page, "STATIC", tmp_path)
    monkeypatch.setattr(page, "MODULES", ["js/main.js"])
    os.utime(tmp_path / "js" / "main.js", (1000, 1000))
    assert page.bundle_is_fresh()
    assert '<script type="module" src="/static/build/page.js">' in client.get("/").get_data(as_text=True)
    os.utime(tmp_path / "js" / "main.js", None)  # edited after the build: the modules are served
    assert not page.bundle_is_fresh()
    html = client.get("/").get_data(as_text=True)
    assert "build/page.js" not in html and '<script type="module" src="/static/js/main.js">' in html
    app.config["PAGE_BUNDLE"] = True
    assert "build/page.js" in client.get("/").get_data(as_text=True)


@pytest.mark.parametrize("payload", [{}, {"frames": 0}, {"frames": 51}, {"frames": "3"}, {"frames": True},
                                     {"frames": 2, "backward": "yes"}, {"frames": 2, "track_ids": "all"},
                                     {"frames": 2, "track_ids": [1.5]}])
def test_bad_track_through_requests_change_nothing(client, payload):
    reply = client.post(f"{BASE}/track_through", json=payload)
    assert reply.status_code == 400, reply.get_json()
    assert client.get(f"/api/frames/{SYN_SEQ}/0000000001/annotation").get_json()["revision"] == 0


def test_track_through_route_saves_each_frame(client, synthetic_root):
    truth = [o for o in _truth(synthetic_root) if o["label"] in ("Car", "Van", "Truck", "Pedestrian", "Cyclist")]
    boxes = [{"id": f"o{o['id']}", "label": o["label"], "center": o["center"], "size": o["size"], "yaw": o["yaw"],
              "track_id": k} for k, o in enumerate(truth)]
    assert client.put(f"{BASE}/annotation", json={"revision": 0, "boxes": boxes}).status_code == 200
    body = jobs.result(client, client.post(f"{BASE}/track_through", json={"frames": 5}))
    assert body["frames"] == ["0000000001", "0000000002"]
    assert any("ends" in n for n in body["notes"])
    saved = client.get(f"/api/frames/{SYN_SEQ}/0000000002/annotation").get_json()
    assert saved["revision"] == 1 and {b["track_id"] for b in saved["boxes"]} >= {b["track_id"] for b in boxes}


def test_review_route_says_what_is_left_to_check(client):
    box = {"id": "r1", "label": "Car", "center": [10.0, 0.0, -1.0], "size": [4.0, 1.8, 1.5], "yaw": 0.0,
           "track_id": 4, "source": "tracked"}
    assert client.put(f"{BASE}/annotation", json={"revision": 0, "boxes": [box]}).status_code == 200
    body = client.get(f"/api/sequences/{SYN_SEQ}/review").get_json()
    assert body["tracks"] == [{"track_id": 4, "label": "Car", "cells": "m.."}]
    assert body["unverified"] == {FRAME: ["r1"]} and body["counts"]["machine-made"] == 1
    assert client.get("/api/sequences/nope/review").status_code == 404


def test_errors_are_json_and_every_answer_says_nosniff(client, monkeypatch):
    r = client.get("/api/nothing-here")
    assert r.status_code == 404 and r.is_json and r.headers["X-Content-Type-Options"] == "nosniff"
    r = client.get(f"{BASE}/oneclick")  # a POST route
    assert r.status_code == 405 and r.is_json and r.get_json()["error"] == "method_not_allowed"
    import app.api.sequences as sequences

    def broken():
        raise RuntimeError("secret internals /etc/passwd")

    monkeypatch.setattr(sequences, "get_state", broken)
    r = client.get("/api/sequences")
    assert r.status_code == 500 and r.is_json and r.get_json()["error"] == "internal_error"
    assert b"secret" not in r.data and b"Traceback" not in r.data
    page = client.get("/")
    assert "frame-ancestors 'none'" in page.headers["Content-Security-Policy"]
    assert client.get("/api/sequences/x/export?format=kitti").headers["X-Frame-Options"] == "DENY"


def test_the_class_table_is_served_once_with_its_groups_and_the_sure_score(client):
    from latte.oneclick import SIZE_PRIORS
    from latte.proposals.config import SURE_SCORE

    table = client.get("/api/classes").get_json()
    assert table["sure_score"] == SURE_SCORE
    assert {"Car", "Van", "Truck"} <= set(table["vehicles"]) and set(table["people"]) == {"Pedestrian", "Cyclist"}
    assert table["size_priors"]["Car"] == list(SIZE_PRIORS["Car"])
    assert table["click_reach"] >= 20.0  # one-click looks at the boxes this near a click (the page sends those)
    assert set(table["vehicles"]) | set(table["people"]) <= set(table["classes"])


def test_what_a_box_s_provenance_lets_the_tool_take_from_it():
    from latte.annotation import BoxAnnotation
    from latte.geometry import Box3D
    from latte.proposals.config import SURE_SCORE
    from latte.provenance import checked, known_vehicles, sure_proposal

    def box(source, verified=False, score=None, x=10.0, label="Car"):
        return BoxAnnotation(id=f"{source}{x}", box=Box3D((x, 0.0, -0.9), (4.0, 1.7, 1.5), 0.0), label=label,
                             source=source, verified=verified, attributes={} if score is None else {"score": score})

    assert checked(box("manual")) and checked(box("imported")) and checked(box("tracked", verified=True))
    assert not checked(box("tracked")) and not checked(box("auto", score=0.9)) and not checked(box("oneclick"))
    assert sure_proposal(box("auto", score=SURE_SCORE)) and not sure_proposal(box("auto", score=SURE_SCORE - 0.01))
    assert not sure_proposal(box("auto", score=True)) and not sure_proposal(box("tracked", score=0.9))
    boxes = [box("oneclick", x=10.0), box("tracked", x=20.0), box("auto", score=0.9, x=30.0),
             box("auto", score=0.1, x=40.0), box("manual", x=50.0, label="Pedestrian")]
    known = known_vehicles(boxes, (100.0, 0.0, 0.0))
    assert [b.center[0] for b in known] == [10.0, 30.0]
    assert [b.center[0] for b in known_vehicles(boxes, (10.0, 0.0, -0.9))] == [30.0]  # the clicked one is out


def test_a_new_box_gets_its_track_when_it_is_first_saved_and_offers_spend_none(client, app, tmp_path):
    """Boxes offered (a click, proposals, a place) carry no track id: nobody kept them yet.  Saved in a
    sequence, each new box without one gets a track of its own; a saved box whose track the annotator
    cleared keeps none; a stale save spends no id."""
    store = app.extensions["latte"].store
    base = f"/api/frames/{SYN_SEQ}/0000000002"
    offered = client.post(f"{base}/propose").get_json()["boxes"]
    assert offered and all(b["track_id"] is None for b in offered)
    counter = store.allocate_track_ids(SYN_SEQ)[0]  # where the counter stands (this spends one)
    saved = client.put(f"{base}/annotation", json={"revision": 0, "boxes": offered[:2]}).get_json()
    tracks = [b["track_id"] for b in saved["boxes"]]
    assert tracks == [counter + 1, counter + 2]
    cleared = [dict(saved["boxes"][0], track_id=None), saved["boxes"][1]]
    again = client.put(f"{base}/annotation", json={"revision": 1, "boxes": cleared}).get_json()
    assert [b["track_id"] for b in again["boxes"]] == [None, counter + 2]
    stale = client.put(f"{base}/annotation", json={"revision": 1, "boxes": offered[2:3]})
    assert stale.status_code == 409
    assert store.allocate_track_ids(SYN_SEQ)[0] == counter + 3  # the stale save spent nothing
