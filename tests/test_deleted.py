"""What the annotator deleted stays deleted: the store remembers it, proposals and tracking keep off it."""

from __future__ import annotations

import numpy as np
import pytest

from latte.annotation import BoxAnnotation
from latte.dataset import Dataset
from latte.deleted import at_deleted, deleted_here
from latte.frame import read_frame
from latte.geometry import Box3D
from latte.proposals import Proposal
from latte.store import AnnotationStore
from latte.synthetic import make_drive, write_raw_sequence
from latte.tracking.ego import transform_box
from latte.tracking.poses import SequencePoses
from latte.tracking.sequence import propagate_frames

POST = Box3D((12.0, 6.0, -1.0), (0.4, 0.4, 2.5), 0.0)  # a sign post, wrongly boxed
CAR = Box3D((10.0, -3.0, -0.9), (4.2, 1.8, 1.5), 0.0)


def test_a_deleted_box_is_remembered_until_its_deletion_is_undone(tmp_path):
    store = AnnotationStore(tmp_path)
    post, car = BoxAnnotation("post", POST, "Misc", track_id=1), BoxAnnotation("car", CAR, "Car", track_id=2)
    store.save("s", "f", 0, [post, car])
    assert store.load("s", "f").deleted == ()
    store.save("s", "f", 1, [car])  # the annotator deletes the post
    assert [b.id for b in store.load("s", "f").deleted] == ["post"]
    assert store.load("s", "f").deleted[0].box == POST  # as it was, in the frame's coordinates
    store.save("s", "f", 2, [car])  # saved again: still remembered
    assert [b.id for b in store.load("s", "f").deleted] == ["post"]
    store.save("s", "f", 3, [post, car])  # undo: the same box is back
    assert store.load("s", "f").deleted == ()
    store.save("s", "f", 4, [post])  # the car deleted, then a fresh box drawn on it: not deleted after all
    store.save("s", "f", 5, [post, BoxAnnotation("car2", Box3D((10.1, -3.0, -0.9), (4.3, 1.8, 1.5), 0.0), "Car")])
    assert store.load("s", "f").deleted == ()
    assert store.load("s", "f").to_json()["deleted"] == []


def test_what_lies_where_a_box_was_deleted():
    deleted = [BoxAnnotation("post", POST, "Misc")]
    assert at_deleted(Box3D((12.05, 6.0, -1.0), (0.5, 0.5, 2.4), 0.3), deleted) is not None
    assert at_deleted(Box3D((14.0, 6.0, -1.0), (0.5, 0.5, 2.4), 0.0), deleted) is None
    hedge = [BoxAnnotation("hedge", Box3D((12.0, 6.0, -1.0), (8.0, 1.0, 1.0), 0.0), "Misc")]
    walker = Box3D((12.0, 6.0, -1.0), (0.6, 0.6, 1.7), 0.0)
    assert at_deleted(walker, hedge) is None  # a person before a deleted hedge is not the hedge


def test_other_frames_deletions_come_through_the_poses():
    move = np.eye(4)
    move[0, 3] = 5.0  # the sensor drove 5 m along x from frame a to frame b
    poses = {"a": np.eye(4), "b": move}
    memory = {"a": (BoxAnnotation("post", POST, "Misc"),)}
    [seen] = deleted_here(memory, "b", poses)
    assert seen.box.center == pytest.approx((7.0, 6.0, -1.0))  # 5 m nearer, the same place in the world
    assert deleted_here(memory, "b", None) == []  # without poses only a frame's own count
    assert [b.id for b in deleted_here(memory, "a", None)] == ["post"]


@pytest.fixture(scope="module")
def drive(tmp_path_factory):
    scenes, truth = make_drive(n_frames=3)
    root = tmp_path_factory.mktemp("drive")
    write_raw_sequence(scenes, root)
    dataset = Dataset.discover(root)
    seq = next(iter(dataset.sequences.values()))
    poses = SequencePoses("odometry", {r.frame_id: truth[k] for k, r in enumerate(seq.frames)})
    return dataset, seq, poses


def test_tracking_proposes_nothing_new_where_a_static_thing_was_deleted(drive, tmp_path):
    dataset, seq, poses = drive
    store = AnnotationStore(tmp_path)
    f0, f1 = seq.frames[0].frame_id, seq.frames[1].frame_id
    post = BoxAnnotation("post", POST, "Misc", track_id=1, source="auto")
    store.save(seq.id, f0, 0, [post])
    store.save(seq.id, f0, 1, [])  # deleted: a sign post is no object to annotate
    there = transform_box(POST, np.linalg.inv(poses.poses[f1]) @ poses.poses[f0])  # the post, seen from frame 1
    assert np.hypot(*np.subtract(there.center[:2], POST.center[:2])) > 0.5  # the sensor moved on

    def proposer(ref):  # what whole-frame proposals find in frame 1: the post again, and a newcomer
        return [Proposal(there, "Pedestrian", 0.9, "shape", 80),
                Proposal(Box3D((20.0, -6.0, -0.9), (4.2, 1.8, 1.5), 0.0), "Car", 0.9, "shape", 200)]

    cache = {}

    def index_of(ref):
        return cache.setdefault(ref.frame_id, read_frame(ref.velodyne).index)

    store.save(seq.id, f0, 2, [BoxAnnotation("car", CAR, "Car", track_id=2, verified=True)])
    result = propagate_frames(dataset, store, index_of, seq.id, f0, f1, poses=poses, propose=proposer)
    new = [b for b in result.boxes if b.attributes.get("new")]
    assert [b.label for b in new] == ["Car"]  # the newcomer; not the post
    assert any("deleted there" in n for n in result.notes)
    # Undone (the post saved back where it was), the memory goes with it.
    revision = store.load(seq.id, f0).revision
    store.save(seq.id, f0, revision, [*store.load(seq.id, f0).boxes, post])
    result = propagate_frames(dataset, store, index_of, seq.id, f0, f1, poses=poses, propose=proposer)
    assert not any("deleted there" in n for n in result.notes)


def test_a_track_deleted_in_a_frame_is_not_carried_there_again(drive, tmp_path):
    dataset, seq, poses = drive
    store = AnnotationStore(tmp_path)
    f0, f1 = seq.frames[0].frame_id, seq.frames[1].frame_id
    cache = {}

    def index_of(ref):
        return cache.setdefault(ref.frame_id, read_frame(ref.velodyne).index)

    index = index_of(seq.frames[0])
    # Any two objects of the street, boxed where one-click finds them, as the annotator verified them.
    from latte.oneclick import NoObjectError, one_click

    boxes = []
    for k in np.argsort(np.hypot(index.object_xyz[:, 0], index.object_xyz[:, 1])):
        try:
            fit = one_click(index, index.object_xyz[k]).box
        except NoObjectError:
            continue
        if all(not b.box.contains(np.array([fit.center]))[0] and np.hypot(*np.subtract(b.box.center[:2],
               fit.center[:2])) > 3 for b in boxes):
            boxes.append(BoxAnnotation(f"b{len(boxes)}", fit, "Car", track_id=len(boxes) + 1, verified=True))
        if len(boxes) == 2:
            break
    store.save(seq.id, f0, 0, boxes)
    first = propagate_frames(dataset, store, index_of, seq.id, f0, f1, poses=poses)
    carried = {b.track_id for b in first.boxes}
    assert carried == {1, 2}
    store.save(seq.id, f1, 0, first.boxes)
    store.save(seq.id, f1, 1, [b for b in first.boxes if b.track_id == 2])  # track 1's box deleted there
    again = propagate_frames(dataset, store, index_of, seq.id, f0, f1, poses=poses)
    assert {b.track_id for b in again.boxes} == {2}
    assert any("track(s) 1 were deleted" in n for n in again.notes)


def test_propose_keeps_off_what_the_annotator_deleted_in_the_frame(client):
    from synthetic_data import SYN_SEQ

    base = f"/api/frames/{SYN_SEQ}/0000000000"
    proposed = client.post(f"{base}/propose", json={}).get_json()
    assert proposed["deleted_places"] == 0
    boxes = proposed["boxes"]
    assert len(boxes) >= 3
    saved = client.put(f"{base}/annotation", json={"revision": 0, "boxes": boxes}).get_json()
    gone = boxes[0]
    saved = client.put(f"{base}/annotation", json={"revision": saved["revision"], "boxes": boxes[1:]}).get_json()
    assert [b["id"] for b in saved["deleted"]] == [gone["id"]]
    again = client.post(f"{base}/propose", json={}).get_json()
    assert again["deleted_places"] >= 1
    place = Box3D(gone["center"], gone["size"], gone["yaw"])
    assert not any(at_deleted(Box3D(b["center"], b["size"], b["yaw"]), [BoxAnnotation("x", place)])
                   for b in again["boxes"])
    assert len(again["boxes"]) == len(boxes) - again["deleted_places"]
    client.put(f"{base}/annotation", json={"revision": saved["revision"], "boxes": boxes})  # undone
    assert client.post(f"{base}/propose", json={}).get_json()["deleted_places"] == 0


def test_a_proposal_deleted_before_any_save_is_remembered_too(client, tmp_path):
    """The page offers proposals unsaved; the annotator deletes the false ones and saves (N): the
    save names them, and they are remembered as any deleted box (not proposed there again)."""
    from synthetic_data import SYN_SEQ

    base = f"/api/frames/{SYN_SEQ}/0000000001"
    boxes = client.post(f"{base}/propose", json={}).get_json()["boxes"]
    gone, kept = boxes[0], boxes[1:]
    saved = client.put(f"{base}/annotation", json={"revision": 0, "boxes": kept, "deleted": [gone]}).get_json()
    assert [b["id"] for b in saved["deleted"]] == [gone["id"]]
    assert client.post(f"{base}/propose", json={}).get_json()["deleted_places"] >= 1
    # A box named deleted that the save keeps is not deleted; a malformed one is a 400, nothing saved.
    kept_too = client.put(f"{base}/annotation", json={"revision": saved["revision"], "boxes": kept,
                                                      "deleted": [kept[0]]}).get_json()
    assert [b["id"] for b in kept_too["deleted"]] == [gone["id"]]
    bad = client.put(f"{base}/annotation", json={"revision": kept_too["revision"], "boxes": kept,
                                                 "deleted": [{"id": "x"}]})
    assert bad.status_code == 400
    assert client.get(f"{base}/annotation").get_json()["revision"] == kept_too["revision"]
    store = AnnotationStore(tmp_path / "s")  # the store's own word for it
    store.save("s", "f", 0, [BoxAnnotation("car", CAR, "Car")], deleted=[BoxAnnotation("post", POST, "Misc")])
    assert [b.id for b in store.load("s", "f").deleted] == ["post"]


def test_a_tracked_box_on_one_of_the_frame_s_own_boxes_merges_with_it():
    from latte.tracking.config import DEFAULT_TRACKING
    from latte.tracking.propagate import PropagationResult, _add

    here = Box3D((10.3, -3.0, -0.9), (4.2, 1.8, 1.5), 0.0)  # where the track's box went in this frame
    clicked = BoxAnnotation("c", CAR, "Car", track_id=7, source="oneclick")  # a one-click box there already
    verified_track = BoxAnnotation("v", Box3D((9.0, -3.0, -0.9), (4.5, 1.9, 1.6), 0.0), "Van", track_id=3,
                                   verified=True)
    result = PropagationResult(boxes=[clicked])
    _add(result, 1, {3}, 3, verified_track, Box3D(here.center, (4.5, 1.9, 1.6), 0.0), False, DEFAULT_TRACKING)
    [merged] = result.boxes  # one box of the object: the clicked one's id, the track's id, size and class
    assert (merged.id, merged.track_id, merged.label, merged.box.size) == ("c", 3, "Van", (4.5, 1.9, 1.6))
    assert result.merged == 1 and "no second box" in result.notes[0]
    # An unverified track meets it: the frame's own fit stays, with the track's id.
    result = PropagationResult(boxes=[clicked])
    _add(result, 1, {3}, 3, BoxAnnotation("t", here, "Car", track_id=3, source="tracked"), here, False,
         DEFAULT_TRACKING)
    assert [(b.id, b.track_id, b.box) for b in result.boxes] == [("c", 3, CAR)]
    # A verified box there is the annotator's: kept to the bit, no second box.
    mine = BoxAnnotation("m", CAR, "Car", track_id=7, verified=True)
    result = PropagationResult(boxes=[mine])
    _add(result, 1, {3}, 3, verified_track, here, False, DEFAULT_TRACKING)
    assert result.boxes == [mine]
    # Elsewhere, the track's box is added.
    result = PropagationResult(boxes=[clicked])
    _add(result, 1, {3}, 3, verified_track, Box3D((20.0, 4.0, -0.9), (4.5, 1.9, 1.6), 0.0), False, DEFAULT_TRACKING)
    assert [b.track_id for b in result.boxes] == [7, 3]
