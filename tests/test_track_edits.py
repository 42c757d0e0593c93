"""A track edited as one: its class in every frame, two tracks merged, one split at a frame; each
edit says what it wrote, and that is undone (and redone) as one step."""

from __future__ import annotations

from synthetic_data import SYN_SEQ

FRAMES = ["0000000000", "0000000001", "0000000002"]
SEQ = f"/api/sequences/{SYN_SEQ}"


def _box(box_id, track, x, label="Car", verified=False):
    return {"id": box_id, "track_id": track, "label": label, "center": [x, 2.0, -0.9], "size": [4.0, 1.7, 1.5],
            "yaw": 0.0, "source": "tracked", "verified": verified}


def _save(client, frame, boxes):
    revision = client.get(f"/api/frames/{SYN_SEQ}/{frame}/annotation").get_json()["revision"]
    reply = client.put(f"/api/frames/{SYN_SEQ}/{frame}/annotation", json={"revision": revision, "boxes": boxes})
    assert reply.status_code == 200, reply.get_json()


def _boxes(client, frame):
    return {b["id"]: b for b in client.get(f"/api/frames/{SYN_SEQ}/{frame}/annotation").get_json()["boxes"]}


def _undo(client, written):
    """Undo an edit's ``written`` ({frame: [before, after]}) as the page does: each frame back to before."""
    reply = client.post(f"{SEQ}/restore_frames", json={"frames": {f: [after, before] for f, (before, after)
                                                                    in written.items()}})
    assert reply.status_code == 200, reply.get_json()
    return reply.get_json()["revisions"]


def test_a_track_s_class_changes_in_every_frame_and_comes_back_in_one_undo(client):
    for k, frame in enumerate(FRAMES):
        _save(client, frame, [_box(f"a{k}", 7, 10 + k, "Van", verified=k == 0), _box(f"b{k}", 8, 20 + k)])
    reply = client.post(f"{SEQ}/tracks/relabel", json={"track_id": 7, "label": "Car", "skip": FRAMES[2]})
    assert reply.status_code == 200, reply.get_json()
    written = reply.get_json()["written"]
    assert sorted(written) == FRAMES[:2]  # the page's own frame is the page's to change
    assert _boxes(client, FRAMES[0])["a0"]["label"] == "Car"  # the annotator said it: the verified box too
    assert _boxes(client, FRAMES[0])["a0"]["verified"] is True
    assert _boxes(client, FRAMES[1])["a1"]["label"] == "Car"
    assert _boxes(client, FRAMES[1])["b1"]["label"] == "Car"  # another track: as it was
    assert _boxes(client, FRAMES[2])["a2"]["label"] == "Van"
    undone = _undo(client, written)
    assert [_boxes(client, f)[f"a{k}"]["label"] for k, f in enumerate(FRAMES[:2])] == ["Van", "Van"]
    # Redo: each frame brought back to what the edit wrote.
    redo = {f: [undone[f], after] for f, (_, after) in written.items()}
    assert client.post(f"{SEQ}/restore_frames", json={"frames": redo}).status_code == 200
    assert _boxes(client, FRAMES[1])["a1"]["label"] == "Car"
    assert client.post(f"{SEQ}/tracks/relabel", json={"track_id": 7, "label": "Plane"}).status_code == 400


def test_an_undo_over_a_frame_saved_since_is_refused_and_writes_nothing(client):
    for k, frame in enumerate(FRAMES):
        _save(client, frame, [_box(f"a{k}", 7, 10 + k, "Van")])
    written = client.post(f"{SEQ}/tracks/relabel", json={"track_id": 7, "label": "Truck"}).get_json()["written"]
    assert sorted(written) == FRAMES
    _save(client, FRAMES[1], [_box("a1", 7, 11, "Truck", verified=True)])  # the annotator went on working there
    frames = {f: [after, before] for f, (before, after) in written.items()}
    reply = client.post(f"{SEQ}/restore_frames", json={"frames": frames})
    assert reply.status_code == 409, reply.get_json()
    assert all(b["label"] == "Truck" for f in FRAMES for b in _boxes(client, f).values())  # not one undone
    bad = client.post(f"{SEQ}/restore_frames", json={"frames": {FRAMES[0]: [1, "x"]}})
    assert bad.status_code == 400
    assert client.post(f"{SEQ}/restore_frames", json={"frames": {"nope": [1, 0]}}).status_code == 404


def test_two_tracks_of_one_object_merge_unless_a_frame_holds_both(client):
    _save(client, FRAMES[0], [_box("a0", 3, 10)])
    _save(client, FRAMES[1], [_box("b1", 4, 11)])  # the tracker lost it and gave it a new id
    _save(client, FRAMES[2], [_box("b2", 4, 12), _box("c2", 5, 30)])
    refused = client.post(f"{SEQ}/tracks/merge", json={"track_id": 5, "into": 4})
    assert refused.status_code == 422 and FRAMES[2] in refused.get_json()["detail"], refused.get_json()
    assert _boxes(client, FRAMES[2])["c2"]["track_id"] == 5  # nothing written
    # The page's own frame counts too: there it holds both.
    held = client.post(f"{SEQ}/tracks/merge", json={"track_id": 4, "into": 3, "skip": FRAMES[1],
                                                    "skip_track_ids": [3, 4]})
    assert held.status_code == 422
    reply = client.post(f"{SEQ}/tracks/merge", json={"track_id": 4, "into": 3})
    assert reply.status_code == 200, reply.get_json()
    assert reply.get_json()["track_id"] == 3 and sorted(reply.get_json()["written"]) == FRAMES[1:]
    assert [_boxes(client, f)[i]["track_id"] for f, i in zip(FRAMES, ["a0", "b1", "b2"], strict=True)] == [3, 3, 3]
    assert client.post(f"{SEQ}/tracks/merge", json={"track_id": 3, "into": 3}).status_code == 422
    assert client.post(f"{SEQ}/tracks/merge", json={"track_id": 99, "into": 3}).status_code == 422


def test_a_track_split_at_a_frame_goes_on_as_a_new_track(client):
    for k, frame in enumerate(FRAMES):
        _save(client, frame, [_box(f"a{k}", 6, 10 + k), _box(f"z{k}", 40, 30)])
    reply = client.post(f"{SEQ}/tracks/split", json={"track_id": 6, "at_frame": FRAMES[1]})
    assert reply.status_code == 200, reply.get_json()
    new = reply.get_json()["track_id"]
    assert new not in (6, 40) and sorted(reply.get_json()["written"]) == FRAMES[1:]
    assert [_boxes(client, f)[f"a{k}"]["track_id"] for k, f in enumerate(FRAMES)] == [6, new, new]
    _undo(client, reply.get_json()["written"])
    assert [_boxes(client, f)[f"a{k}"]["track_id"] for k, f in enumerate(FRAMES)] == [6, 6, 6]
    first = client.post(f"{SEQ}/tracks/split", json={"track_id": 6, "at_frame": FRAMES[0]})
    assert first.status_code == 422 and "nothing to split" in first.get_json()["detail"]
    assert client.post(f"{SEQ}/tracks/split", json={"track_id": 6, "at_frame": "nope"}).status_code == 404
