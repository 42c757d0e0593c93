import math

import numpy as np
import pytest

from latte.annotation import BoxAnnotation
from latte.dataset import Dataset
from latte.frame import prepare_frame, read_frame
from latte.geometry import Box3D, bev_iou
from latte.store import AnnotationStore
from latte.synthetic import make_sequence, write_raw_sequence
from latte.tracking.ego import transform_box, velo_poses
from latte.tracking.kalman import BoxTrack, align_yaw
from latte.tracking.propagate import propagate
from latte.tracking.sequence import propagate_frames

PERIOD = 0.1


@pytest.fixture(scope="module")
def sequence():
    """Cars at constant speed, turning, accelerating and braking, pedestrians, cyclists; one car hidden in frame 4."""
    scenes = make_sequence(seed=1, n_frames=12, hidden={4: {1}})
    indexes = []
    for scene in scenes:
        indexes.append(prepare_frame(scene.points).index)
    return scenes, indexes


def _truth(scene):
    return {o.track_id: o for o in scene.objects if o.is_object}


def _tracks_from_truth(scenes, t):
    tracks = {}
    for tid, obj in _truth(scenes[t]).items():
        history = [((t - 1) * PERIOD, _truth(scenes[t - 1])[tid].box), (t * PERIOD, obj.box)]
        tracks[tid] = (BoxAnnotation(f"b{tid}", obj.box, obj.label, track_id=tid, verified=True), history)
    return tracks


def test_filter_learns_velocity_and_predicts():
    track = BoxTrack(Box3D((0, 0, -1), (4, 1.8, 1.5), 0.0), 0.0)
    for k in range(1, 5):
        track.observe(Box3D((k * 1.0, 0, -1), (4, 1.8, 1.5), 0.0), k * 0.1)  # 10 m/s along x
    assert track.speed == pytest.approx(10.0, rel=0.1)
    predicted = track.predict(0.5)
    assert predicted.center[0] == pytest.approx(5.0, abs=0.15)
    assert predicted.size == pytest.approx((4, 1.8, 1.5), abs=0.05)


def test_yaw_flip_of_a_symmetric_box_is_not_a_turn():
    assert align_yaw(math.pi - 0.05, 0.0) == pytest.approx(-0.05)
    assert align_yaw(0.1, 0.0) == pytest.approx(0.1)


def test_one_step_follows_every_kind_of_motion(sequence):
    """>= 90 % of objects with >= 30 points: centre error <= 0.3 m and BEV IoU >= 0.7; ids kept."""
    scenes, indexes = sequence
    good = total = 0
    for t in range(1, 11):
        result = propagate(_tracks_from_truth(scenes, t), (t + 1) * PERIOD, indexes[t + 1], [])
        truth = _truth(scenes[t + 1])
        assert sorted(b.track_id for b in result.boxes) == sorted(truth)  # no track lost or duplicated
        for box in result.boxes:
            obj = truth[box.track_id]
            if np.count_nonzero(scenes[t + 1].point_ids == obj.id) < 30:
                continue
            error = math.hypot(box.box.center[0] - obj.box.center[0], box.box.center[1] - obj.box.center[1])
            total += 1
            good += error <= 0.3 and bev_iou(box.box, obj.box) >= 0.7
            assert box.source == "tracked" and box.verified is False
    assert total > 50 and good / total >= 0.9


def test_a_hidden_object_keeps_its_predicted_box(sequence):
    scenes, indexes = sequence
    result = propagate(_tracks_from_truth(scenes, 3), 4 * PERIOD, indexes[4], [])
    [hidden] = [b for b in result.boxes if b.track_id == 1]
    assert hidden.attributes["predicted"] is True and hidden.verified is False
    truth = _truth(scenes[4])[1].box
    assert math.hypot(hidden.box.center[0] - truth.center[0], hidden.box.center[1] - truth.center[1]) < 0.5
    assert any("track 1" in note for note in result.notes)


def test_existing_boxes_are_associated_not_duplicated(sequence):
    scenes, indexes = sequence
    truth = _truth(scenes[2])
    existing = [BoxAnnotation("mine", truth[0].box, truth[0].label)]  # drawn by hand, no track id yet
    result = propagate(_tracks_from_truth(scenes, 1), 2 * PERIOD, indexes[2], existing)
    assert result.associated == 1
    assert [b.id for b in result.boxes if b.track_id == 0] == ["mine"]
    assert len(result.boxes) == len(truth)


def _chain(scenes, indexes, steps):
    """Propagate frame by frame from truth at frames 0-1, never correcting; return the last boxes."""
    tracks = _tracks_from_truth(scenes, 1)
    for t in range(2, 2 + steps):
        result = propagate(tracks, t * PERIOD, indexes[t], [])
        for box in result.boxes:
            ann, history = tracks[box.track_id]
            tracks[box.track_id] = (box, (history + [(t * PERIOD, box.box)])[-5:])
    return result.boxes, 1 + steps


def test_ten_steps_without_correction(sequence):
    scenes, indexes = sequence
    boxes, last = _chain(scenes, indexes, 10)
    truth = _truth(scenes[last])
    within = [b for b in boxes
              if math.hypot(*np.subtract(b.box.center[:2], truth[b.track_id].box.center[:2])) <= 0.5]
    # Measured 6 of 8 on this sequence; bench/bench_tracking.py reports 20 of 24 over three.
    assert len(within) >= 6
    assert len({b.track_id for b in boxes}) == len(truth)  # no id switches or losses


def test_ego_motion_moves_boxes_into_the_new_frame():
    T_velo_imu = np.eye(4)
    first = np.array([49.0, 8.4, 100.0, 0.0, 0.0, 0.0])
    moved = first.copy()
    moved[1] += 10 / (6378137.0 * math.pi / 180 * math.cos(math.radians(49.0)))  # ~10 m east
    p0, p1 = velo_poses([first, moved], T_velo_imu)
    box = Box3D((20.0, 0.0, -1.0), (4, 2, 1.5), 0.0)
    seen_later = transform_box(box, np.linalg.inv(p1) @ p0)
    assert seen_later.center[0] == pytest.approx(10.0, abs=0.05)  # 10 m closer after driving 10 m along x


def test_propagation_through_the_store(tmp_path):
    scenes = make_sequence(seed=1, n_frames=3)
    root = tmp_path / "data"
    drive = write_raw_sequence(scenes, root, date="2000_01_01", drive=5)
    dataset = Dataset.discover(root)
    store = AnnotationStore(tmp_path / "ann")
    seq = dataset.sequence(drive.name)
    first = [BoxAnnotation(f"o{o.id}", o.box, o.label) for o in _truth(scenes[0]).values()]  # no track ids yet
    store.save(seq.id, seq.frames[0].frame_id, 0, first)
    cache = {}

    def index_of(ref):
        if ref.frame_id not in cache:
            cache[ref.frame_id] = read_frame(ref.velodyne).index
        return cache[ref.frame_id]

    result = propagate_frames(dataset, store, index_of, seq.id, seq.frames[0].frame_id, seq.frames[1].frame_id)
    source = store.load(seq.id, seq.frames[0].frame_id)
    assert source.revision == 1  # answering where the boxes go writes no annotation
    assert sorted(b.track_id for b in result.boxes) == sorted(result.source_track_ids.values())
    assert set(result.source_track_ids) == {b.id for b in first}
    assert result.refound >= 5
    box_of_track = {t: box_id for box_id, t in result.source_track_ids.items()}
    start = {f"o{o.id}": o for o in _truth(scenes[0]).values()}
    refound = [b for b in result.boxes if not b.attributes["predicted"]]
    for box in refound:  # each re-found box is its own object, one step on
        obj = _truth(scenes[1])[start[box_of_track[box.track_id]].track_id]
        assert np.hypot(*np.subtract(box.box.center[:2], obj.box.center[:2])) < 0.5
    again = AnnotationStore(tmp_path / "ann")  # a restart: the counter hands out new ids only
    later = propagate_frames(dataset, again, index_of, seq.id, seq.frames[0].frame_id, seq.frames[1].frame_id)
    assert not set(later.source_track_ids.values()) & set(result.source_track_ids.values())
