"""A verified box is the truth for its track: tracking on from it keeps its direction, size, class and id."""

from __future__ import annotations

import math

import numpy as np

from latte.annotation import BoxAnnotation
from latte.dataset import Dataset
from latte.frame import read_frame
from latte.geometry import Box3D, wrap_angle
from latte.store import AnnotationStore
from latte.synthetic import make_sequence, write_raw_sequence
from latte.tracking.sequence import track_through

FRAMES = 11


def _recording(tmp_path, seed: int, frames: int, drive: int):
    """A synthetic recording on disk: its scenes, dataset, sequence, an empty store, an index reader."""
    scenes = make_sequence(seed=seed, n_frames=frames)
    written = write_raw_sequence(scenes, tmp_path / "data", date="2000_01_01", drive=drive)
    dataset = Dataset.discover(tmp_path / "data")
    cache = {}

    def index_of(ref):
        return cache.setdefault(ref.frame_id, read_frame(ref.velodyne).index)

    return scenes, dataset, dataset.sequence(written.name), AnnotationStore(tmp_path / "ann"), index_of


def test_ten_frames_tracked_from_verified_boxes_keep_what_the_annotator_said(tmp_path):
    scenes, dataset, seq, store, index_of = _recording(tmp_path, seed=2, frames=FRAMES, drive=4)

    truth = [{o.track_id: o for o in s.objects if o.is_object} for s in scenes]
    vehicles = [t for t, o in truth[0].items() if o.label in ("Car", "Van", "Truck")
                and np.count_nonzero(scenes[0].point_ids == o.id) >= 100]
    assert len(vehicles) >= 3
    # The annotator's frame 0: every other vehicle turned to face backwards (a truck parked the other
    # way round, say), each a little longer than the truth, and one called a Van.
    said = {}
    for k, t in enumerate(vehicles):
        box = truth[0][t].box
        yaw = wrap_angle(box.yaw + math.pi) if k % 2 == 0 else box.yaw
        said[t] = BoxAnnotation(f"v{t}", Box3D(box.center, (box.size[0] + 0.2, *box.size[1:]), yaw),
                                "Van" if k == 0 else truth[0][t].label, track_id=t, verified=True)
    store.save(seq.id, seq.frames[0].frame_id, 0, list(said.values()))
    track_through(dataset, store, index_of, seq.id, seq.frames[0].frame_id, FRAMES - 1)
    seen = 0
    for k in range(1, FRAMES):
        boxes = [b for b in store.load(seq.id, seq.frames[k].frame_id).boxes if b.track_id in said]
        assert len(boxes) == len({b.track_id for b in boxes})  # one box a track
        for b in boxes:
            mine = said[b.track_id]
            assert b.label == mine.label
            assert b.box.size == mine.box.size
            # The direction the annotator gave, carried with the object's turn: never turned back.
            turn = wrap_angle(truth[k][b.track_id].box.yaw - truth[0][b.track_id].box.yaw)
            assert abs(wrap_angle(b.box.yaw - (mine.box.yaw + turn))) < math.radians(30), (k, b.track_id)
            seen += 1
    assert seen >= 0.8 * len(said) * (FRAMES - 1)
    assert all(np.isfinite(b.box.center).all() for b in store.load(seq.id, seq.frames[-1].frame_id).boxes)


def test_a_turn_verified_after_tracking_reaches_the_frames_tracked_before(tmp_path):
    """Tracked first, then turned around and resized in frame 0 and verified: tracking again from
    there turns and resizes the track's unverified boxes in the frames it reaches, where they were."""
    scenes, dataset, seq, store, index_of = _recording(tmp_path, seed=3, frames=6, drive=5)

    truth = {o.track_id: o for o in scenes[0].objects if o.is_object}
    tid = next(t for t, o in truth.items() if o.label == "Car" and np.count_nonzero(scenes[0].point_ids == o.id) >= 100)
    first = BoxAnnotation("c", truth[tid].box, "Car", track_id=tid)
    store.save(seq.id, seq.frames[0].frame_id, 0, [first])
    track_through(dataset, store, index_of, seq.id, seq.frames[0].frame_id, 5)
    before = {k: next(b for b in store.load(seq.id, seq.frames[k].frame_id).boxes if b.track_id == tid)
              for k in range(1, 6)}
    box = truth[tid].box
    turned = Box3D(box.center, (box.size[0] + 0.3, *box.size[1:]), wrap_angle(box.yaw + math.pi))
    store.save(seq.id, seq.frames[0].frame_id, 1, [BoxAnnotation("c", turned, "Car", track_id=tid, verified=True)])
    track_through(dataset, store, index_of, seq.id, seq.frames[0].frame_id, 5)
    for k in range(1, 6):
        [now] = [b for b in store.load(seq.id, seq.frames[k].frame_id).boxes if b.track_id == tid]
        assert now.id == before[k].id  # the same box, turned where it was
        assert abs(wrap_angle(now.box.yaw - before[k].box.yaw - math.pi)) < math.radians(1)
        assert now.box.size == turned.size
