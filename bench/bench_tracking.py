"""Tracking: one-step quality and drift on synthetic truth, the real raw sequence, speed.

    python bench/bench_tracking.py

Synthetic (seeds 1-3, 12 frames, a car hidden in frame 4 of each): after one step
from truth, the share of objects with >= 30 points within 0.3 m and BEV IoU 0.7;
after 10 uncorrected steps, how many tracks are within 0.5 m.  Real KITTI raw
(30 frames): one-click boxes on the vehicles of frame 0 propagated frame by frame
to frame 29, never corrected; survival (re-found on the points, not predicted) and
drift from a fresh one-click at the tracked place.  Speed: 20 boxes one frame.
"""

from __future__ import annotations

import math
import statistics

import numpy as np
from common import median_ms, real_frames

from latte.annotation import BoxAnnotation
from latte.dataset import load_points
from latte.frame import prepare_frame
from latte.geometry import Box3D, bev_iou
from latte.oneclick import NoObjectError, one_click
from latte.synthetic import make_sequence
from latte.tracking.propagate import propagate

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


def real() -> None:
    refs = [r for s, r in real_frames() if s.layout == "kitti_raw"]
    if not refs:
        return
    indexes = [_index(load_points(r.velodyne)) for r in refs]
    # Vehicles of frame 0: one-click on a grid of seeds in front, keep distinct vehicle-sized boxes.
    first = indexes[0]
    boxes: list[Box3D] = []
    xyz = first.object_xyz
    height = xyz[:, 2] - first.ground_model.ground_z(xyz[:, :2])
    candidates = np.flatnonzero((np.hypot(xyz[:, 0], xyz[:, 1]) < 40) & (height > 0.5) & (height < 1.5))
    for k in candidates[:: max(1, len(candidates) // 400)]:
        try:
            result = one_click(first, xyz[k])
        except NoObjectError:
            continue
        if result.shape_class in ("Car", "Van") and len(result.point_indices) >= 50 and all(
                bev_iou(result.box, b) < 0.1 for b in boxes):
            boxes.append(result.box)
    tracks = {tid: (BoxAnnotation(f"v{tid}", b, "Car", track_id=tid), [(0.0, b)]) for tid, b in enumerate(boxes)}
    predicted_last = {}
    for t in range(1, len(refs)):
        result = propagate(tracks, t * PERIOD, indexes[t], [])
        for box in result.boxes:
            _, history = tracks[box.track_id]
            if not box.attributes["predicted"]:
                history = (history + [(t * PERIOD, box.box)])[-5:]
            tracks[box.track_id] = (box, history)
            predicted_last[box.track_id] = box.attributes["predicted"]
    last = indexes[-1]
    drifts = []
    for ann, _ in tracks.values():
        near = last.object_xyz[np.argmin(np.linalg.norm(last.object_xyz - np.asarray(ann.box.center), axis=1))]
        try:
            fresh = one_click(last, near, label="Car").box
            drifts.append(math.dist(fresh.center[:2], ann.box.center[:2]))
        except NoObjectError:
            drifts.append(float("nan"))
    alive = sum(not p for p in predicted_last.values())
    print(f"real KITTI raw, {len(boxes)} vehicles one-clicked in frame 0, propagated to frame {len(refs) - 1}")
    print(f"  tracks re-found on the points in the last frame: {alive}/{len(boxes)}")
    finite = [d for d in drifts if math.isfinite(d)]
    if finite:
        print(f"  drift from a fresh one-click at the tracked place: median {statistics.median(finite):.2f} m,"
              f" max {max(finite):.2f} m ({len(finite)} re-clicked)")
    # Speed: 20 boxes one frame.
    sample = (list(tracks.items()) * 20)[:20]
    twenty = {k: (replace_id(ann, k), history) for k, (_, (ann, history)) in enumerate(sample)}
    ms = median_ms(lambda: propagate(twenty, len(refs) * PERIOD, last, []), repeat=15, warmup=2)
    print(f"speed: propagating 20 boxes one frame (real frame, cached)   {ms:7.1f} ms median   target <= 100")


def replace_id(ann: BoxAnnotation, tid: int) -> BoxAnnotation:
    from dataclasses import replace

    return replace(ann, track_id=tid)


if __name__ == "__main__":
    synthetic()
    real()
