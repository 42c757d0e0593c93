import math
from dataclasses import replace

import numpy as np
import pytest

from latte.annotation import BoxAnnotation
from latte.dataset import Dataset
from latte.frame import prepare_frame, read_frame
from latte.geometry import Box3D, bev_iou
from latte.store import AnnotationStore
from latte.synthetic import make_drive, make_sequence, write_raw_sequence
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
        # every track is a box or reported hidden (no points where predicted), none twice
        assert sorted([b.track_id for b in result.boxes] + list(result.hidden)) == sorted(truth)
        for tid in result.hidden:
            assert np.count_nonzero(scenes[t + 1].point_ids == truth[tid].id) == 0
        for box in result.boxes:
            obj = truth[box.track_id]
            if np.count_nonzero(scenes[t + 1].point_ids == obj.id) < 30:
                continue
            error = math.hypot(box.box.center[0] - obj.box.center[0], box.box.center[1] - obj.box.center[1])
            total += 1
            good += error <= 0.3 and bev_iou(box.box, obj.box) >= 0.7
            assert box.source == "tracked" and box.verified is False
    assert total > 50 and good / total >= 0.9


def test_a_hidden_object_gets_no_box_but_its_prediction_is_reported(sequence):
    scenes, indexes = sequence
    result = propagate(_tracks_from_truth(scenes, 3), 4 * PERIOD, indexes[4], [])
    assert 1 not in {b.track_id for b in result.boxes}  # no box where the frame has no points
    truth = _truth(scenes[4])[1].box
    hidden = result.hidden[1]
    assert math.hypot(hidden.center[0] - truth.center[0], hidden.center[1] - truth.center[1]) < 0.5
    assert any("track 1" in note and "hidden" in note for note in result.notes)


def test_a_box_not_re_found_where_there_are_points_stays_predicted(sequence):
    scenes, _ = sequence
    ann, _ = _tracks_from_truth(scenes, 3)[0]
    # the car's track is predicted where only a thin pole stands: points there, but nothing to fit
    there = Box3D((60.0, -40.0, ann.box.center[2]), ann.box.size, ann.box.yaw)
    pole = np.array([[60.0, -40.0, z, 0.5] for z in np.linspace(-1.4, 0.6, 12)])
    index = prepare_frame(np.vstack([scenes[4].points, pole]).astype(np.float32)).index
    tracks = {0: (replace(ann, box=there), [(2 * PERIOD, there), (3 * PERIOD, there)])}
    result = propagate(tracks, 4 * PERIOD, index, [])
    [box] = result.boxes
    assert box.attributes["predicted"] is True and box.verified is False and not result.hidden


def test_existing_boxes_are_associated_not_duplicated(sequence):
    scenes, indexes = sequence
    truth = _truth(scenes[2])
    existing = [BoxAnnotation("mine", truth[0].box, truth[0].label)]  # drawn by hand, no track id yet
    result = propagate(_tracks_from_truth(scenes, 1), 2 * PERIOD, indexes[2], existing)
    assert result.associated == 1
    assert [b.id for b in result.boxes if b.track_id == 0] == ["mine"]
    assert len(result.boxes) == len(truth)


def _chain(scenes, indexes, steps):
    """Propagate frame by frame from truth at frames 0-1, never correcting; return each track's last
    place (its box, or its prediction where it is hidden) and the last frame."""
    tracks = _tracks_from_truth(scenes, 1)
    for t in range(2, 2 + steps):
        result = propagate(tracks, t * PERIOD, indexes[t], [])
        for box in result.boxes:
            ann, history = tracks[box.track_id]
            tracks[box.track_id] = (box, (history + [(t * PERIOD, box.box)])[-5:])
        # a hidden track is looked for again from its history (as propagate_frames does)
        assert sorted(tracks) == sorted([b.track_id for b in result.boxes] + list(result.hidden))
    return {**{b.track_id: b.box for b in result.boxes}, **result.hidden}, 1 + steps


def test_ten_steps_without_correction(sequence):
    scenes, indexes = sequence
    where, last = _chain(scenes, indexes, 10)
    truth = _truth(scenes[last])
    assert sorted(where) == sorted(truth)  # no id switches or losses
    within = [t for t, box in where.items() if math.dist(box.center[:2], truth[t].box.center[:2]) <= 0.5]
    # Measured 6 of 8 on this sequence; bench/bench_tracking.py reports 20 of 24 over three.
    assert len(within) >= 6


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


def _recording(tmp_path, scenes, drive):
    root = tmp_path / "data"
    written = write_raw_sequence(scenes, root, date="2000_01_01", drive=drive)
    dataset = Dataset.discover(root)
    seq = dataset.sequence(written.name)
    cache = {}

    def index_of(ref):
        if ref.frame_id not in cache:
            cache[ref.frame_id] = read_frame(ref.velodyne).index
        return cache[ref.frame_id]

    return dataset, AnnotationStore(tmp_path / "ann"), seq, index_of


def _saved_truth(store, seq, scenes, t, leave_out=()):
    boxes = [BoxAnnotation(f"o{o.id}-{t}", o.box, o.label, track_id=tid, verified=True)
             for tid, o in _truth(scenes[t]).items() if tid not in leave_out]
    store.save(seq.id, seq.frames[t].frame_id, store.load(seq.id, seq.frames[t].frame_id).revision, boxes)


def test_a_track_hidden_in_one_frame_is_looked_for_again_in_the_next(tmp_path):
    scenes = make_sequence(seed=1, n_frames=4, hidden={2: {1}})
    dataset, store, seq, index_of = _recording(tmp_path, scenes, 6)
    for t in (0, 1):
        _saved_truth(store, seq, scenes, t)
    f = [r.frame_id for r in seq.frames]
    into_hidden = propagate_frames(dataset, store, index_of, seq.id, f[1], f[2])
    assert 1 in into_hidden.hidden and 1 not in {b.track_id for b in into_hidden.boxes}
    store.save(seq.id, f[2], 0, into_hidden.boxes)  # accepted as tracked: the hidden car has no box there
    after = propagate_frames(dataset, store, index_of, seq.id, f[2], f[3])
    [back] = [b for b in after.boxes if b.track_id == 1]
    truth = _truth(scenes[3])[1].box
    assert not back.attributes["predicted"]
    assert math.dist(back.box.center[:2], truth.center[:2]) < 0.3


def test_a_deleted_box_where_its_object_is_seen_is_not_brought_back(tmp_path):
    scenes = make_sequence(seed=1, n_frames=4)
    dataset, store, seq, index_of = _recording(tmp_path, scenes, 7)
    _saved_truth(store, seq, scenes, 0)
    _saved_truth(store, seq, scenes, 1, leave_out={2})  # the annotator deleted track 2 in frame 1
    assert np.count_nonzero(scenes[1].point_ids == _truth(scenes[1])[2].id) > 30
    result = propagate_frames(dataset, store, index_of, seq.id, seq.frames[1].frame_id, seq.frames[2].frame_id)
    assert 2 not in {b.track_id for b in result.boxes} and 2 not in result.hidden


def test_objects_entering_a_frame_are_proposed_as_new_tracks(tmp_path):
    from latte.proposals import propose

    scenes = make_sequence(seed=1, n_frames=2)
    dataset, store, seq, index_of = _recording(tmp_path, scenes, 8)
    truth = _truth(scenes[1])
    newcomer = max((tid for tid, o in truth.items() if o.label == "Car"),
                   key=lambda tid: np.count_nonzero(scenes[1].point_ids == truth[tid].id))
    _saved_truth(store, seq, scenes, 0, leave_out={newcomer})  # as if the car were not there in frame 0
    f = [r.frame_id for r in seq.frames]
    plain = propagate_frames(dataset, store, index_of, seq.id, f[0], f[1])
    result = propagate_frames(dataset, store, index_of, seq.id, f[0], f[1], propose=lambda r: propose(index_of(r)))
    new = [b for b in result.boxes if b.attributes.get("new")]
    assert not any(b.attributes.get("new") for b in plain.boxes)
    assert sorted(b.track_id for b in result.boxes if not b.attributes.get("new")) == \
        sorted(b.track_id for b in plain.boxes)  # the tracks are the same with proposals or without
    car = truth[newcomer].box
    [found] = [b for b in new if math.dist(b.box.center[:2], car.center[:2]) < 0.5]
    assert found.source == "auto" and found.verified is False and found.label == "Car"
    tracked_ids = {b.track_id for b in result.boxes if not b.attributes.get("new")}
    assert found.track_id is not None and found.track_id not in tracked_ids
    assert len({b.track_id for b in new}) == len(new)
    for b in new:  # a proposal never doubles a tracked box
        assert all(bev_iou(b.box, t.box) < 0.1 for t in result.boxes if not t.attributes.get("new"))
    assert any("new object" in note for note in result.notes)


def test_a_single_keyframe_stays_put_only_where_the_part_it_left_is_hidden():
    """Seen once, a box that slid 0.6 m away from the sensor keeps its old place only when the strip it
    left is hidden behind something nearer (a parked car behind), not when that strip is in plain view."""
    from latte.tracking.config import TrackingConfig
    from latte.tracking.refit import _left_part_hidden

    predicted = Box3D((20.0, 0.0, -1.0), (5.0, 2.0, 2.1), 0.0)
    fitted = Box3D((20.6, 0.0, -1.0), (5.0, 2.0, 2.1), 0.0)  # slid away from the sensor
    rng = np.random.default_rng(0)
    own = np.c_[rng.uniform(18.1, 23.1, 400), rng.uniform(-1, 1, 400), rng.uniform(-1.9, 0.0, 400)]
    # rays towards the strip (x 17.5-18.1) hit a wall 30 m out: the strip is in view and empty
    beyond = np.c_[np.full(300, 30.0), rng.uniform(-1.7, 1.7, 300), rng.uniform(-2.9, 0.1, 300)]
    # ... or a car parked 2.6 m nearer hides it (and whatever is behind it)
    occluder = np.c_[np.full(300, 15.5), rng.uniform(-1.5, 1.5, 300), rng.uniform(-1.6, 0.0, 300)]
    config = TrackingConfig()

    from latte.oneclick import FrameIndex

    flat = np.c_[rng.uniform(0, 40, 5000), rng.uniform(-10, 10, 5000), np.full(5000, -2.05), np.zeros(5000)]
    ground = prepare_frame(flat.astype(np.float32)).index.ground_model  # the road under it, its points aside

    def index(*parts):
        xyz = np.vstack(parts)
        return FrameIndex(np.c_[xyz, np.zeros(len(xyz))].astype(np.float32), np.zeros(len(xyz), dtype=bool), ground)

    # Behind the parked car the sensor sees nothing of the object: its rays end on the car.
    at_car = own[:, 1:] * (15.5 / own[:, :1])  # where each ray passes x = 15.5: (y, z)
    seen = own[~((np.abs(at_car[:, 0]) <= 1.5) & (at_car[:, 1] >= -1.6) & (at_car[:, 1] <= 0.0))]
    assert len(seen) < 20
    assert not _left_part_hidden(index(own, beyond), predicted, fitted, config)
    assert _left_part_hidden(index(seen, occluder), predicted, fitted, config)
    # a box that barely moved has nothing to decide
    assert not _left_part_hidden(index(seen, occluder), predicted,
                                 Box3D((20.05, 0.0, -1.0), (5.0, 2.0, 2.1), 0.0), config)
    # Moved away from the sensor with nothing nearer: its own rays cross the empty strip it left,
    # and a few stray points nearer do not make that strip hidden.
    stray = np.c_[np.full(10, 16.0), rng.uniform(-0.5, 0.5, 10), rng.uniform(-1.0, -0.5, 10)]
    assert not _left_part_hidden(index(own, stray), predicted, fitted, config)


def test_a_single_keyframe_stays_put_where_the_part_the_fit_left_still_holds_points():
    """Seen once, a fit that slid 0.6 m onto a pole beside a parked van (the van's rear still in the
    strip it left) keeps the van's old place; where that strip is empty the object moved."""
    from latte.tracking.config import TrackingConfig
    from latte.tracking.refit import _left_part_occupied

    predicted = Box3D((20.0, 0.0, -1.0), (5.0, 2.0, 2.1), 0.0)
    fitted = Box3D((20.6, 0.0, -1.0), (5.0, 2.0, 2.1), 0.0)
    rng = np.random.default_rng(0)
    van = np.c_[rng.uniform(17.5, 22.5, 400), rng.uniform(-1, 1, 400), rng.uniform(-1.9, 0.0, 400)]
    moved = van + [0.6, 0.0, 0.0]  # the same van 0.6 m on: nothing left behind
    pole = np.c_[rng.normal(22.9, 0.03, 60), rng.normal(0.0, 0.03, 60), rng.uniform(-1.9, 2.0, 60)]
    config = TrackingConfig()

    def points(*parts, taken=()):
        xyz = np.vstack(parts)  # the points around the prediction that no other track's box holds
        return xyz[~np.any([box.contains(xyz) for box in taken], axis=0)] if taken else xyz

    assert _left_part_occupied(points(van, pole), predicted, fitted, config)
    assert not _left_part_occupied(points(moved, pole), predicted, fitted, config)
    # points of another track's box in that strip are that object's, not this one's
    behind = Box3D((17.0, 0.0, -1.0), (2.0, 2.2, 2.2), 0.0)
    assert _left_part_occupied(points(moved, pole, van[van[:, 0] < 18.1]), predicted, fitted, config)
    assert not _left_part_occupied(points(moved, pole, van[van[:, 0] < 18.1], taken=[behind]), predicted, fitted,
                                   config)
    # a box that barely moved has nothing to decide
    assert not _left_part_occupied(points(van, pole), predicted, Box3D((20.05, 0.0, -1.0), (5.0, 2.0, 2.1), 0.0),
                                   config)


def test_along_an_axis_seen_edge_on_the_re_fit_stays_near_the_prediction():
    """A car side-on at 20 m shows 2 m of its 4.2 m side: where along its length the box lies the points
    do not say, so it stays as near the prediction as holding them allows; across (the side seen
    squarely) the fit's place stands."""
    from latte.tracking.config import TrackingConfig
    from latte.tracking.refit import _edge_on_follows_prediction

    rng = np.random.default_rng(0)
    side = np.c_[rng.uniform(-1.0, 1.0, 200), np.full(200, 19.2), rng.uniform(-1.5, -0.2, 200)]
    fitted = Box3D((1.1, 20.0, -0.9), (4.2, 1.6, 1.5), 0.0)  # grown away along its length: lo face at -1
    predicted = Box3D((0.3, 20.1, -0.9), (4.2, 1.6, 1.5), 0.0)
    config = TrackingConfig()
    out = _edge_on_follows_prediction(fitted, predicted, side, config)
    assert out.center[0] == pytest.approx(0.3, abs=1e-6)  # the prediction, within [-1.1, 1.1]
    assert out.center[1] == pytest.approx(20.0, abs=1e-6)  # across: the fit's
    far = Box3D((5.0, 20.1, -0.9), (4.2, 1.6, 1.5), 0.0)  # a prediction the points do not allow
    assert _edge_on_follows_prediction(fitted, far, side, config).center[0] == pytest.approx(1.1, abs=0.02)
    # seen end-on instead (the car ahead, its rear squarely): the fit stands
    ahead = Box3D((20.0, 0.0, -0.9), (4.2, 1.6, 1.5), 0.0)
    rear = np.c_[np.full(100, 17.9), rng.uniform(-0.8, 0.8, 100), rng.uniform(-1.5, -0.2, 100)]
    assert _edge_on_follows_prediction(ahead, Box3D((20.4, 0.0, -0.9), (4.2, 1.6, 1.5), 0.0), rear,
                                       config).center[0] == pytest.approx(20.0, abs=1e-6)


@pytest.mark.parametrize("x", [13.0, 15.15, 20.0])
def test_an_oncoming_car_seen_once_is_re_found_where_it_came_to(x):
    """An oncoming car falls apart into its front and its cabin (the bonnet, seen grazing, leaves a gap);
    seen once, its prediction is its old place 1.5 m on, nearest the cabin.  The re-fit's next start is
    a cluster the first box does not hold (the front), whose box holds more: the car where it is."""
    from test_oneclick import _index, _scene

    from latte.tracking.config import TrackingConfig
    from latte.tracking.refit import refit

    scene = _scene(("Car", x, 1.0, 3.1, (4.2, 1.75, 1.5)))
    truth = scene.objects[0].box
    predicted = Box3D((truth.center[0] + 1.5, truth.center[1], truth.center[2]), truth.size, truth.yaw)
    fitted = refit(_index(scene.points), predicted, "Car", TrackingConfig(), reach=3.0, taken=[])
    assert fitted is not None
    assert math.dist(fitted.center[:2], truth.center[:2]) <= 0.3, fitted
    assert bev_iou(fitted, truth) >= 0.7


def test_a_far_car_s_rear_read_as_its_side_does_not_turn_the_track():
    """A parked car 58 m away leaves 17 points on its rear: a car-sized footprint fits them as its side
    too, turned a quarter.  No car turns that far in a frame: that re-fit is not the object, and the
    track keeps its place (the world-frame prediction of a parked car is right)."""
    from latte.tracking.ego import transform_box

    scenes, poses = make_drive(n_frames=2)
    before, after = ([o for o in s.objects if o.label == "Car" and o.track_id == 12][0] for s in scenes)
    assert np.count_nonzero(scenes[1].point_ids == after.id) < 30  # far and sparse
    predicted = transform_box(before.box, np.linalg.inv(poses[1]) @ poses[0])
    tracks = {12: (BoxAnnotation("b", predicted, "Car", track_id=12), [(0.0, predicted)])}
    result = propagate(tracks, 0.1, prepare_frame(scenes[1].points).index, [])
    (box,) = [b for b in result.boxes if b.track_id == 12]
    assert math.dist(box.box.center[:2], after.box.center[:2]) <= 0.3, box.box
    assert abs(math.remainder(box.box.yaw - after.box.yaw, math.pi)) <= 0.1



def test_a_prediction_holds_the_points_on_its_faces_that_noise_put_just_outside():
    """A van's near side seen from the sensor: its points lie on the predicted box's face, half of
    them just outside by range noise.  A re-fit box slid 0.6 m along the side (its rear hidden)
    puts its face at their outer extreme.  The prediction holds them as well as the slid box does."""
    from latte.tracking.config import TrackingConfig
    from latte.tracking.refit import _prediction_holds

    rng = np.random.default_rng(0)
    predicted = Box3D((24.0, 10.4, -0.6), (5.0, 2.0, 2.1), 0.0)
    side = np.column_stack([rng.uniform(21.6, 26.4, 300), 9.4 + rng.normal(0, 0.03, 300),
                            rng.uniform(-1.5, 0.3, 300)])  # the near side, y = 9.4
    slid = Box3D((24.6, 10.4 + (side[:, 1].min() - 9.4), -0.6), (5.0, 2.0, 2.1), 0.0)
    config = TrackingConfig()
    assert _prediction_holds(predicted, slid, side, config)
    assert not _prediction_holds(predicted, slid, side, replace(config, holds_margin=0.0))  # before
    elsewhere = side + np.array([3.0, 0.0, 0.0])  # points the prediction does not hold
    assert not _prediction_holds(predicted, Box3D((27.0, 10.4, -0.6), (5.0, 2.0, 2.1), 0.0), elsewhere, config)


def test_a_rider_seen_over_a_parked_car_is_followed_not_left_at_its_old_place():
    """Seen once, a cyclist whose bicycle a car near the sensor hides shows only its rider, over
    the middle: any box of its length holds those points after a step, but the box follows them
    (it stayed where it was, 0.45 m behind, while a parked car hid the strip it left)."""
    from latte.synthetic import GroundShape, SceneObject, on_ground, render_scene

    ground = GroundShape()
    truth = []
    indexes = []
    for x, y in ((19.08, 9.55), (19.34, 9.85)):  # 0.4 m along its heading in one frame
        made = [SceneObject(0, "Car", on_ground(ground, "Car", 5.73, 3.68, -2.91, (4.2, 1.75, 1.5)), track_id=0),
                SceneObject(1, "Cyclist", on_ground(ground, "Cyclist", x, y, 0.86, (1.8, 0.6, 1.75)), track_id=1)]
        scene = render_scene(made, np.random.default_rng(7), ground=ground)
        truth.append(scene.objects[1].box)
        indexes.append(prepare_frame(scene.points).index)
        rider = scene.points[scene.point_ids == 1, :3]
        assert rider[:, 2].min() - indexes[-1].ground_model.ground_z(rider[:1, :2])[0] > 1.0  # no bicycle seen
    tracks = {1: (BoxAnnotation("c", truth[0], "Cyclist", track_id=1), [(0.0, truth[0])])}
    box = propagate(tracks, 0.1, indexes[1], []).boxes[0].box
    assert math.dist(box.center[:2], truth[1].center[:2]) <= 0.2 and bev_iou(box, truth[1]) >= 0.7, box


def _parked_car_beside_a_kerb(rng, car_x=12.0, behind=None):
    """A parked car's seen side and rear beside a kerb, on flat ground; ``behind``: the x of the rear
    face of another car parked behind it (further from the sensor) in the row."""
    x0, x1 = car_x - 2.1, car_x + 2.1
    side = np.c_[rng.uniform(x0, x1, 500), np.full(500, 3.1), rng.uniform(-1.6, -0.25, 500)]  # seen face
    rear = np.c_[np.full(200, x0), rng.uniform(3.1, 4.9, 200), rng.uniform(-1.6, -0.25, 200)]
    kerb = np.c_[rng.uniform(8.0, 16.0, 300), rng.uniform(4.95, 5.15, 300), rng.uniform(-1.58, -1.5, 300)]
    ground = np.c_[rng.uniform(0, 30, 20000), rng.uniform(-10, 10, 20000), rng.normal(-1.73, 0.01, 20000)]
    parts = [side, rear, kerb, ground]
    if behind is not None:
        parts.append(np.c_[np.full(200, behind), rng.uniform(3.1, 4.9, 200), rng.uniform(-1.6, -0.25, 200)])
        parts.append(np.c_[rng.uniform(behind, behind + 4.2, 500), np.full(500, 3.1), rng.uniform(-1.6, -0.25, 500)])
    xyz = np.vstack(parts)
    return prepare_frame(np.c_[xyz, np.zeros(len(xyz))].astype(np.float32)).index


@pytest.mark.parametrize("behind", [None, 15.1])
def test_a_parked_car_seen_once_takes_the_quick_re_fit_where_it_stands_clear(monkeypatch, behind):
    """Seen once, a track has no velocity: its object may have moved as far as its class can.  A parked
    car standing clear, with nothing along its heading within that reach, is re-fitted on the points
    near its prediction alone (no cluster search).  With a car parked 1 m behind it in the row, what
    lies beyond its end may be itself moved: the cluster search decides; the box stays on it either way."""
    import latte.tracking.refit as module

    car = Box3D((12.0, 4.0, -0.98), (4.2, 1.8, 1.5), 0.0)
    index = _parked_car_beside_a_kerb(np.random.default_rng(0), behind=behind)
    calls = []
    full = module.one_click
    monkeypatch.setattr(module, "one_click", lambda *a, **k: calls.append(1) or full(*a, **k))
    tracks = {1: (BoxAnnotation("b1", car, "Car", track_id=1, verified=True), [(0.0, car)])}
    (box,) = [b.box for b in propagate(tracks, PERIOD, index, []).boxes]
    assert (calls == []) == (behind is None)
    assert math.dist(box.center[:2], car.center[:2]) < 0.1 and bev_iou(box, car) > 0.9


def test_a_car_seen_once_that_moved_is_searched_for_not_re_fitted_where_it_was(monkeypatch):
    """Seen once, a car that drove 1.6 m on (out of the quick re-fit's gate) shows in the gate the part
    of itself short of the gate's edge; a box of its size around that part lies too far from the
    prediction: the cluster search finds the whole car where it came to."""
    import latte.tracking.refit as module

    car = Box3D((12.0, 4.0, -0.98), (4.2, 1.8, 1.5), 0.0)
    index = _parked_car_beside_a_kerb(np.random.default_rng(0), car_x=13.6)
    calls = []
    full = module.one_click
    monkeypatch.setattr(module, "one_click", lambda *a, **k: calls.append(1) or full(*a, **k))
    tracks = {1: (BoxAnnotation("b1", car, "Car", track_id=1, verified=True), [(0.0, car)])}
    (box,) = [b.box for b in propagate(tracks, PERIOD, index, []).boxes]
    assert calls
    assert abs(box.center[0] - 13.6) < 0.15 and abs(box.center[1] - 4.0) < 0.15, box


def test_a_tracked_car_beside_a_kerb_takes_the_quick_re_fit(monkeypatch):
    """A track with a velocity re-fits on the points near its prediction alone where the object
    stands clear; a kerb's low points just beside a parked car do not stand in the way (they are
    not the car), so no cluster search is needed and the box stays on the car."""
    import latte.tracking.refit as module

    rng = np.random.default_rng(0)
    car = Box3D((12.0, 4.0, -0.98), (4.2, 1.8, 1.5), 0.0)
    side = np.c_[rng.uniform(9.9, 14.1, 500), np.full(500, 3.1), rng.uniform(-1.6, -0.25, 500)]  # seen face
    rear = np.c_[np.full(200, 9.9), rng.uniform(3.1, 4.9, 200), rng.uniform(-1.6, -0.25, 200)]
    kerb = np.c_[rng.uniform(8.0, 16.0, 300), rng.uniform(4.95, 5.15, 300), rng.uniform(-1.58, -1.5, 300)]
    ground = np.c_[rng.uniform(0, 30, 20000), rng.uniform(-10, 10, 20000), rng.normal(-1.73, 0.01, 20000)]
    xyz = np.vstack([side, rear, kerb, ground])
    index = prepare_frame(np.c_[xyz, np.zeros(len(xyz))].astype(np.float32)).index
    assert np.count_nonzero(Box3D((12.0, 5.05, -1.54), (8.0, 0.2, 0.08), 0.0).contains(index.object_xyz)) > 100
    calls = []
    full = module.one_click
    monkeypatch.setattr(module, "one_click", lambda *a, **k: calls.append(1) or full(*a, **k))
    tracks = {1: (BoxAnnotation("b1", car, "Car", track_id=1, verified=True), [(0.0, car), (PERIOD, car)])}
    result = propagate(tracks, 2 * PERIOD, index, [])
    (box,) = [b.box for b in result.boxes]
    assert calls == []  # the quick re-fit stood
    assert math.dist(box.center[:2], car.center[:2]) < 0.1 and bev_iou(box, car) > 0.9


def test_a_walker_seen_in_the_world_frame_heads_where_it_goes():
    """A pedestrian walking at 1.4 m/s along the street, boxed in five frames with a heading 1 rad
    off (its points do not tell which way it faces): carried into the next frame through the poses,
    its box heads the way it walks.  Without the poses (the ego motion in every velocity) the
    heading stays as it was."""
    from latte.tracking.ego import transform_box

    scenes, poses = make_drive(n_frames=6)
    walker = [[o for o in s.objects if o.track_id == 4][0].box for s in scenes]
    to_last = [np.linalg.inv(poses[5]) @ poses[t] for t in range(5)]
    history = [(0.1 * t, transform_box(Box3D(walker[t].center, walker[t].size, walker[t].yaw + 1.0), to_last[t]))
               for t in range(5)]
    tracks = {4: (BoxAnnotation("p", history[-1][1], "Pedestrian", track_id=4), history)}
    index = prepare_frame(scenes[5].points).index
    for world, off in ((True, 0.0), (False, 1.0)):
        (box,) = [b for b in propagate(tracks, 0.5, index, [], world=world).boxes if b.track_id == 4]
        assert not box.attributes["predicted"]
        assert abs(math.remainder(box.box.yaw - walker[5].yaw - off, math.pi)) <= math.radians(15), (world, box.box)


def test_a_heading_the_annotator_turned_holds_for_the_track(tmp_path):
    """Car track 68 was turned to 180 degrees and verified in frames 1-3; each next frame brought it back
    to 1-2 degrees: the filter, fed oldest first, read every later heading as the first one's axis.  The
    size verified holds too."""
    scenes = make_sequence(seed=1, n_frames=5)
    dataset, store, seq, index_of = _recording(tmp_path, scenes, drive=8)
    cars = [tid for tid, o in _truth(scenes[0]).items() if o.label == "Car"
            and all(tid in _truth(scenes[t]) for t in range(5))]
    tid = cars[0]
    for t in range(4):
        o = _truth(scenes[t])[tid]
        yaw = o.box.yaw if t == 0 else math.remainder(o.box.yaw + math.pi, 2 * math.pi)  # turned from frame 1 on
        size = o.box.size if t == 0 else (4.6, 1.9, 1.55)  # and made longer: the annotator's size
        store.save(seq.id, seq.frames[t].frame_id, 0, [BoxAnnotation(
            f"c{t}", Box3D(o.box.center, size, yaw), "Car", track_id=tid, verified=t > 0)])
    result = propagate_frames(dataset, store, index_of, seq.id, seq.frames[3].frame_id, seq.frames[4].frame_id)
    [box] = [b for b in result.boxes if b.track_id == tid]
    truth = _truth(scenes[4])[tid].box
    assert abs(math.remainder(box.box.yaw - truth.yaw - math.pi, 2 * math.pi)) < math.radians(10)
    assert np.hypot(*np.subtract(box.box.center[:2], truth.center[:2])) < 0.5  # and it is still followed
    assert box.box.size == (4.6, 1.9, 1.55)  # the size verified, not the filter's blend nor the points'


def test_tracking_into_boxes_of_other_tracks_merges_them_and_never_changes_a_verified_one(sequence):
    """"track 10 on" into a frame that already held one-click boxes of the same cars (each with a track id
    of its own) left both sets there (23 boxes)."""
    scenes, indexes = sequence
    truth = _truth(scenes[2])
    cars = [tid for tid, o in truth.items() if o.label == "Car"][:2]
    clicked = BoxAnnotation("clicked", truth[cars[0]].box, "Car", track_id=900, source="oneclick")
    checked = BoxAnnotation("checked", truth[cars[1]].box, "Car", track_id=901, source="oneclick", verified=True)
    result = propagate(_tracks_from_truth(scenes, 1), 2 * PERIOD, indexes[2], [clicked, checked])
    assert result.merged == 2 and len(result.boxes) == len(truth)  # one box an object
    by_id = {b.id: b for b in result.boxes}
    assert by_id["clicked"].track_id == cars[0] and by_id["clicked"].box == clicked.box  # the track goes on
    assert by_id["checked"] == checked  # verified: not a value of it changed
    assert not [b for b in result.boxes if b.track_id == cars[1] and b.id != "checked"]


def test_track_through_never_changes_a_verified_box(tmp_path):
    """Verified values (heading, size, class, track id) are the annotator's: tracking ten frames on keeps
    a verified box of a later frame as it was, to the bit."""
    from latte.tracking.sequence import track_through

    scenes = make_sequence(seed=2, n_frames=8)
    dataset, store, seq, index_of = _recording(tmp_path, scenes, drive=9)
    _saved_truth(store, seq, scenes, 0)
    later = [replace(b, box=Box3D(b.box.center, (b.box.size[0] + 0.3, *b.box.size[1:]),
                                  math.remainder(b.box.yaw + math.pi, 2 * math.pi)), label="Van")
             for b in store.load(seq.id, seq.frames[0].frame_id).boxes[:2]]
    moved = [replace(b, id=f"late{k}", box=_truth(scenes[5])[b.track_id].box) for k, b in enumerate(later)
             if b.track_id in _truth(scenes[5])]
    store.save(seq.id, seq.frames[5].frame_id, 0, moved)
    before = [b.to_json() for b in store.load(seq.id, seq.frames[5].frame_id).boxes]
    track_through(dataset, store, index_of, seq.id, seq.frames[0].frame_id, 7)
    after = {b.id: b.to_json() for b in store.load(seq.id, seq.frames[5].frame_id).boxes}
    assert all(after[b["id"]] == b for b in before)
    assert len(after) == len({b["track_id"] for b in after.values()})  # and no second box of a track


def test_a_track_hidden_until_given_up_is_reported_lost_where_its_last_box_is(tmp_path):
    """The review grid shows a track end at its last box: track_through names that frame, not the
    frame where it stopped looking (object 1 leaves no points from frame 3 on)."""
    from latte.tracking.sequence import track_through

    scenes = make_sequence(seed=2, n_frames=9, hidden={k: {1} for k in range(3, 9)})
    dataset, store, seq, index_of = _recording(tmp_path, scenes, drive=8)
    _saved_truth(store, seq, scenes, 0)
    result = track_through(dataset, store, index_of, seq.id, seq.frames[0].frame_id, 8)
    assert result.lost
    for track, frame in result.lost.items():
        holding = [ref.frame_id for ref in seq.frames
                   if any(b.track_id == track for b in store.load(seq.id, ref.frame_id).boxes)]
        assert frame == holding[-1], (track, frame, holding)
