"""Tracking: one-step quality and drift on synthetic truth, the real raw sequence, speed.

    python bench/bench_tracking.py

Synthetic (seeds 1-3, 12 frames, a car hidden in frame 4 of each): after one step
from truth, the share of objects with >= 30 points within 0.3 m and BEV IoU 0.7;
after 10 uncorrected steps, how many tracks are within 0.5 m.  Real KITTI raw
(30 frames): one-click boxes on the vehicles of frame 0 propagated frame by frame
to frame 29 as the page does (saved boxes with the class one-click proposed,
``propagate_frames``), never corrected, without poses and with KISS-ICP odometry poses;
survival (re-found on the points, not predicted) and drift from a fresh one-click at the
tracked place, of the track's class (the target's figure) and guessing the class again;
the hand-checked reference boxes of frames 0, 10 and 20 tracked to a later reference frame
and compared with its reference boxes.
Speed: 20 tracks of the raw drive into the next frame, seen once (the step into frame 1)
and with a velocity (the step into frame 29).
"""

from __future__ import annotations

import math
import statistics
import tempfile
from collections import Counter
from dataclasses import replace
from pathlib import Path

import numpy as np
from common import KITTI_DATA, median_ms, real_frames

from latte.annotation import BoxAnnotation
from latte.dataset import Dataset, load_points
from latte.evaluation import RAW_REFERENCE, matched, reference_frames
from latte.frame import prepare_frame
from latte.geometry import Box3D, bev_iou
from latte.oneclick import NoObjectError, one_click
from latte.store import AnnotationStore
from latte.synthetic import make_sequence
from latte.tracking.ego import transform_box
from latte.tracking.poses import odometry_poses
from latte.tracking.propagate import propagate
from latte.tracking.sequence import propagate_frames

PERIOD = 0.1


def _index(points):
    return prepare_frame(points).index


def _truth(scene):
    return {o.track_id: o for o in scene.objects if o.is_object}


def synthetic() -> None:
    good = total = within = tracks_n = 0
    for seed in (1, 2, 3):
        scenes = make_sequence(seed=seed, n_frames=12, hidden={4: {1}})
        indexes = [_index(s.points) for s in scenes]
        for t in range(1, 11):
            tracks = {tid: (BoxAnnotation(f"b{tid}", o.box, o.label, track_id=tid),
                            [((t - 1) * PERIOD, _truth(scenes[t - 1])[tid].box), (t * PERIOD, o.box)])
                      for tid, o in _truth(scenes[t]).items()}
            for box in propagate(tracks, (t + 1) * PERIOD, indexes[t + 1], []).boxes:
                obj = _truth(scenes[t + 1])[box.track_id]
                if np.count_nonzero(scenes[t + 1].point_ids == obj.id) >= 30:
                    total += 1
                    error = math.dist(box.box.center[:2], obj.box.center[:2])
                    good += error <= 0.3 and bev_iou(box.box, obj.box) >= 0.7
        tracks = {tid: (BoxAnnotation(f"b{tid}", o.box, o.label, track_id=tid),
                        [(0.0, _truth(scenes[0])[tid].box), (PERIOD, o.box)]) for tid, o in _truth(scenes[1]).items()}
        where = {}  # each track's latest place: its box, or where it is predicted while hidden
        for t in range(2, 12):
            result = propagate(tracks, t * PERIOD, indexes[t], [])
            for box in result.boxes:
                _, history = tracks[box.track_id]
                tracks[box.track_id] = (box, (history + [(t * PERIOD, box.box)])[-5:])
                where[box.track_id] = box.box
            where.update(result.hidden)  # a hidden track keeps its history and is looked for next frame
        truth = _truth(scenes[11])
        within += sum(math.dist(where[tid].center[:2], truth[tid].box.center[:2]) <= 0.5 for tid in tracks)
        tracks_n += len(tracks)
    print("synthetic sequences (seeds 1-3)")
    print(f"  one step from truth: {good}/{total} objects with >= 30 points within 0.3 m and BEV IoU >= 0.7"
          f" ({100 * good / total:.1f} %)")
    print(f"  after 10 uncorrected steps: {within}/{tracks_n} tracks within 0.5 m of the truth")


def vehicles(first) -> tuple[list[Box3D], list[str]]:
    """The vehicles of frame 0: one-click on a grid of seeds in front, distinct vehicle-sized boxes,
    and the class one-click proposed for each (which the page saves with the box)."""
    boxes: list[Box3D] = []
    labels: list[str] = []
    xyz = first.object_xyz
    height = xyz[:, 2] - first.ground_model.ground_z(xyz[:, :2])
    candidates = np.flatnonzero((np.hypot(xyz[:, 0], xyz[:, 1]) < 40) & (height > 0.5) & (height < 1.5))
    for k in candidates[:: max(1, len(candidates) // 400)]:
        try:
            result = one_click(first, xyz[k])
        except NoObjectError:
            continue
        if result.shape_class in ("Car", "Van", "Truck") and len(result.point_indices) >= 50 and all(
                bev_iou(result.box, b) < 0.1 for b in boxes):
            boxes.append(result.box)
            labels.append(result.shape_class)
    return boxes, labels


def _carry(dataset, store, seq, refs, indexes, first: list[BoxAnnotation], poses) -> list[int]:
    """Save ``first`` (annotations without track ids) in ``refs[0]`` under new track ids and carry
    them frame by frame through ``refs`` as the page does, never corrected; their track ids."""
    tids = store.allocate_track_ids(seq.id, len(first))
    store.save(seq.id, refs[0].frame_id, 0, [replace(a, track_id=t) for t, a in zip(tids, first, strict=True)])
    for t in range(1, len(refs)):
        result = propagate_frames(dataset, store, lambda r: indexes[r.frame_id], seq.id,
                                  refs[t - 1].frame_id, refs[t].frame_id, poses=poses)
        store.save(seq.id, refs[t].frame_id, 0, result.boxes)
    return tids


def _one_clicked(boxes, labels) -> list[BoxAnnotation]:
    """One-click boxes as the page saves them, with the class one-click proposed."""
    return [BoxAnnotation(f"v{k}", b, label, source="oneclick") for k, (b, label) in enumerate(zip(boxes, labels,
                                                                                                   strict=True))]


def real() -> None:
    found = [(s, r) for s, r in real_frames() if s.layout == "kitti_raw"]
    if not found:
        return
    seq = found[0][0]
    dataset = Dataset.discover(KITTI_DATA)
    refs = list(seq.frames)
    indexes = {r.frame_id: _index(load_points(r.velodyne)) for r in refs}
    first = indexes[refs[0].frame_id]
    boxes, labels = vehicles(first)
    print(f"real KITTI raw, {len(boxes)} vehicles one-clicked in frame 0, propagated frame by frame to frame "
          f"{len(refs) - 1}, never corrected (issue 14's target: >= 10 of 11 re-found, median drift <= 0.3 m)")
    odometry = odometry_poses(seq)
    last = indexes[refs[-1].frame_id]
    for name, poses in (("without poses", None), ("with odometry poses", odometry)):
        with tempfile.TemporaryDirectory() as tmp:
            store = AnnotationStore(Path(tmp))
            tids = _carry(dataset, store, seq, refs, indexes, _one_clicked(boxes, labels), poses)
            final = {b.track_id: b for b in store.load(seq.id, refs[-1].frame_id).boxes}
        alive = [final[t] for t in tids if t in final and not final[t].attributes.get("predicted")]
        # A fresh one-click at the tracked place, of the track's class (the annotator's choice in
        # frame 0: a box of another class's size has its centre elsewhere), and one that guesses
        # the class again from the last frame's points.
        drifts: dict[str, list[float]] = {"of the track's class": [], "guessing its class": []}
        for ann in alive:
            near = last.object_xyz[np.argmin(np.linalg.norm(last.object_xyz - np.asarray(ann.box.center), axis=1))]
            for kind, label in (("of the track's class", ann.label), ("guessing its class", None)):
                try:
                    fresh = one_click(last, near, label=label).box
                    drifts[kind].append(math.dist(fresh.center[:2], ann.box.center[:2]))
                except NoObjectError:
                    pass
        print(f"  {name:<20} re-found on the points in the last frame: {len(alive)}/{len(boxes)}")
        for kind, found in drifts.items():
            drift = (f"median {statistics.median(found):.2f} m, max {max(found):.2f} m ({len(found)} re-clicked)"
                     if found else "none re-clicked")
            print(f"  {'':<20} drift from a fresh one-click {kind} at the tracked place: {drift}")
        if poses is not None:  # where the tracks went in the world: a parked car's stays put
            first_pose = poses.poses[refs[0].frame_id]
            start = {t: transform_box(b, first_pose).center for t, b in zip(tids, boxes, strict=True)}
            moved = sorted(math.dist(start[a.track_id][:2],
                                     transform_box(a.box, poses.poses[refs[-1].frame_id]).center[:2]) for a in alive)
            still = [m for m in moved if m < 0.5]
            if still:
                print(f"  {'':<20} in the world: {len(still)} of the {len(alive)} stayed within 0.5 m of their frame-0 "
                      f"box (parked), median {statistics.median(still):.2f} m; the others moved "
                      + ", ".join(f"{m:.1f}" for m in moved if m >= 0.5) + " m")
    against_reference(dataset, seq, refs, indexes, odometry)
    speed(dataset, seq, refs, indexes, boxes, labels, odometry)


def against_reference(dataset, seq, refs, indexes, poses) -> None:
    """The hand-checked reference boxes of one frame (frames 0, 10 and 20), tracked with odometry
    poses, never corrected, to a later reference frame and matched there one to one (BEV IoU >=
    0.1) with its reference boxes: how many are within 0.3 m and BEV IoU 0.7 of them."""
    path = RAW_REFERENCE / f"{seq.id}.json"
    if not path.is_file():
        return
    reference = reference_frames(path)
    ids = [r.frame_id for r in refs]
    for a, b in ((0, 10), (10, 20), (0, 20)):
        if ids[a] not in reference or ids[b] not in reference:
            continue
        with tempfile.TemporaryDirectory() as tmp:
            store = AnnotationStore(Path(tmp))
            start = reference[ids[a]]
            _carry(dataset, store, seq, refs[a:b + 1], indexes,
                   [BoxAnnotation(f"r{k}", box, label, verified=True) for k, (label, box) in enumerate(start)], poses)
            final = [x for x in store.load(seq.id, ids[b]).boxes if not x.attributes.get("predicted")]
        truth = [box for _, box in reference[ids[b]]]
        pairs = matched([x.box for x in final], truth, 0.1)
        dist = [math.dist(final[i].box.center[:2], truth[j].center[:2]) for i, j in pairs]
        ious = [bev_iou(final[i].box, truth[j]) for i, j in pairs]
        good = sum(1 for d, iou in zip(dist, ious, strict=True) if d <= 0.3 and iou >= 0.7)
        print(f"  reference boxes of frame {a} tracked to frame {b}: {len(final)} of {len(start)} re-found, "
              f"{len(pairs)} match one of its {len(truth)} reference boxes, {good} within 0.3 m and BEV 0.7; "
              f"median distance {statistics.median(dist) if dist else float('nan'):.2f} m, mean BEV "
              f"{np.mean(ious) if ious else float('nan'):.3f}")


def speed(dataset, seq, refs, indexes, boxes, labels, poses) -> list:
    """Propagating 20 boxes one frame as the page does, timed in-process (``propagate`` alone, as
    ``propagate_frames`` calls it; reading the store and moving boxes through the poses aside):
    20 distinct objects one-clicked in frame 0 (the vehicles above, then any other object
    one-click boxes) tracked with odometry poses to frame 29; the step into frame 1 (tracks seen
    once) and the step into frame 29 (tracks with five frames of history, a velocity).  Returns
    the arguments (positional, keyword) of every step's ``propagate``."""
    first = indexes[refs[0].frame_id]
    boxes, labels = list(boxes), list(labels)
    xyz = first.object_xyz
    height = xyz[:, 2] - first.ground_model.ground_z(xyz[:, :2])
    candidates = np.flatnonzero((np.hypot(xyz[:, 0], xyz[:, 1]) < 40) & (height > 0.3) & (height < 1.5))
    for k in candidates[:: max(1, len(candidates) // 2000)]:
        if len(boxes) == 20:
            break
        try:
            result = one_click(first, xyz[k])
        except NoObjectError:
            continue
        if result.shape_class is not None and len(result.point_indices) >= 20 and all(
                bev_iou(result.box, b) == 0.0 for b in boxes):
            boxes.append(result.box)
            labels.append(result.shape_class)
    import latte.tracking.sequence as sequence

    calls = []

    def capture(*args, **kwargs):
        calls.append((args, kwargs))
        return propagate(*args, **kwargs)

    sequence.propagate = capture
    try:
        with tempfile.TemporaryDirectory() as tmp:
            store = AnnotationStore(Path(tmp))
            _carry(dataset, store, seq, refs, indexes, _one_clicked(boxes, labels), poses)
    finally:
        sequence.propagate = propagate
    kinds = Counter(labels)
    print(f"speed: {len(boxes)} objects one-clicked in frame 0 ("
          + ", ".join(f"{n} {k}" for k, n in sorted(kinds.items())) + "), tracked with odometry poses")
    for name, ((tracks, time, index, existing, config), kwargs) in (("seen once, frame 0 -> 1", calls[0]),
                                                                    ("with a velocity, 28 -> 29", calls[-1])):
        ms = median_ms(lambda tracks=tracks, time=time, index=index, existing=existing, config=config, kwargs=kwargs:
                       propagate(tracks, time, index, existing, config, **kwargs), repeat=15, warmup=2)
        print(f"speed: propagating {len(tracks)} tracks one frame, {name:<26} {ms:7.1f} ms median   "
              "target <= 60")
    return calls

if __name__ == "__main__":
    synthetic()
    real()
