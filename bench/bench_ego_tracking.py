"""Tracking while the sensor moves: the synthetic street drive, poses from odometry (no OXTS).

    python bench/bench_ego_tracking.py [--frames 30]

The drive (latte.synthetic.make_drive: ego 8 m/s slowly turning, parked cars, a car ahead,
an oncoming car at 15 m/s, two cars passing each other 1.2 m apart, pedestrians, a cyclist)
is written in the KITTI raw layout; poses come from latte.tracking.poses (KISS-ICP), and
every step runs latte.tracking.sequence.propagate_frames through a store, as the server does.

One step from a single keyframe: each frame's truth saved alone (no history, so no velocity),
tracked into the next frame; the share of objects with >= 30 points within 0.3 m and BEV IoU
>= 0.7 there (target 95 %).  Ten uncorrected steps: frame 0's truth tracked to frame 10, each
step's output saved as the next step's input; the share within 0.5 m (target 90 %) and the
id switches (a track ending on another object than it started on; target 0); and the same ten
steps from a keyframe whose pedestrians and cyclists face 1 rad off: how many head within 15
degrees of their way at the end (they head where they go once they have moved).  With and
without the poses, to show what the ego motion costs.  Interpolation: keyframes of truth 10
frames apart, every frame between filled by latte.tracking.interpolate (target 95 % within
0.3 m and BEV 0.7).
"""

from __future__ import annotations

import argparse
import math
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np
from common import REPO  # noqa: F401  (puts the repository on the path)

from latte.annotation import BoxAnnotation
from latte.dataset import Dataset
from latte.frame import read_frame
from latte.geometry import bev_iou
from latte.store import AnnotationStore
from latte.synthetic import make_drive, write_raw_sequence
from latte.tracking.interpolate import interpolate_track
from latte.tracking.poses import sequence_poses
from latte.tracking.sequence import propagate_frames

MIN_POINTS = 30


def _truth_boxes(scene) -> list[BoxAnnotation]:
    return [BoxAnnotation(f"o{o.id}", o.box, o.label, track_id=o.track_id, verified=True)
            for o in scene.objects if o.is_object]


def _seen(scene) -> dict[int, object]:
    return {o.track_id: o for o in scene.objects
            if o.is_object and np.count_nonzero(scene.point_ids == o.id) >= MIN_POINTS}


def _scored(box: BoxAnnotation, obj, name: str, misses: dict[str, int]) -> bool:
    """Whether the box is within 0.3 m and BEV IoU 0.7 of its object; a miss is counted under ``name``."""
    ok = math.dist(box.box.center[:2], obj.box.center[:2]) <= 0.3 and bev_iou(box.box, obj.box) >= 0.7
    if not ok:
        misses[name] = misses.get(name, 0) + 1
    return ok


def run(scenes, dataset, seq, tmp: Path, poses, index_of) -> None:
    good = total = 0
    misses: dict[str, int] = {}
    for t in range(len(seq.frames) - 1):
        store = AnnotationStore(tmp / f"one-{poses is not None}-{t}")
        store.save(seq.id, seq.frames[t].frame_id, 0, _truth_boxes(scenes[t]))
        result = propagate_frames(dataset, store, index_of, seq.id, seq.frames[t].frame_id,
                                  seq.frames[t + 1].frame_id, poses=poses)
        seen = _seen(scenes[t + 1])
        for box in result.boxes:
            obj = seen.get(box.track_id)
            if obj is None:
                continue
            total += 1
            good += _scored(box, obj, f"{obj.label} {obj.track_id}", misses)
    steps = min(10, len(seq.frames) - 1)
    store = AnnotationStore(tmp / f"ten-{poses is not None}")
    store.save(seq.id, seq.frames[0].frame_id, 0, _truth_boxes(scenes[0]))
    for t in range(steps):
        result = propagate_frames(dataset, store, index_of, seq.id, seq.frames[t].frame_id,
                                  seq.frames[t + 1].frame_id, poses=poses)
        store.save(seq.id, seq.frames[t + 1].frame_id, 0, result.boxes)
    final = store.load(seq.id, seq.frames[steps].frame_id).boxes
    seen = _seen(scenes[steps])
    within = sum(1 for b in final if b.track_id in seen
                 and math.dist(b.box.center[:2], seen[b.track_id].box.center[:2]) <= 0.5)
    everything = {o.track_id: o for o in scenes[steps].objects if o.is_object}
    switches = 0
    for b in final:  # the nearest true object of a track's box is the track's own object
        nearest = min(everything.values(), key=lambda o: math.dist(b.box.center[:2], o.box.center[:2]))
        switches += nearest.track_id != b.track_id and b.track_id in seen
    # The same ten steps from a keyframe whose people and cyclists face 1 rad off (their points
    # barely tell their heading): how many head the way they go at the end.
    store = AnnotationStore(tmp / f"turned-{poses is not None}")
    people = ("Pedestrian", "Cyclist")
    store.save(seq.id, seq.frames[0].frame_id, 0, [
        replace(b, box=replace(b.box, yaw=b.box.yaw + 1.0)) if b.label in people else b
        for b in _truth_boxes(scenes[0])])
    for t in range(steps):
        result = propagate_frames(dataset, store, index_of, seq.id, seq.frames[t].frame_id,
                                  seq.frames[t + 1].frame_id, poses=poses)
        store.save(seq.id, seq.frames[t + 1].frame_id, 0, result.boxes)
    turned = [b for b in store.load(seq.id, seq.frames[steps].frame_id).boxes
              if b.label in people and b.track_id in seen]
    heading = sum(abs(math.remainder(b.box.yaw - seen[b.track_id].box.yaw, math.pi)) <= math.radians(15)
                  for b in turned)
    how = "with odometry poses" if poses is not None else "without poses   "
    print(f"  {how}: one step from a single keyframe {good}/{total} = {good / max(total, 1):.1%} within 0.3 m "
          f"and BEV 0.7 (target 95 %); after {steps} uncorrected steps {within}/{len(seen)} = "
          f"{within / max(len(seen), 1):.0%} within 0.5 m (target 90 %), {switches} id switches (target 0); "
          f"people and cyclists keyframed 1 rad off: {heading}/{len(turned)} head within 15 deg of where they "
          "go after those steps")
    if misses:
        print("    one-step misses (object: steps): " + ", ".join(f"{k}: {v}" for k, v in sorted(misses.items())))


def interpolation(scenes, dataset, seq, tmp: Path, poses, index_of, gap: int = 10) -> None:
    """Keyframes of truth ``gap`` frames apart; every track's frames between them interpolated."""
    store = AnnotationStore(tmp / "interpolation")
    keys = list(range(0, len(seq.frames), gap))
    for t in keys:
        store.save(seq.id, seq.frames[t].frame_id, 0, _truth_boxes(scenes[t]))
    good = total = 0
    misses: dict[str, int] = {}
    tracks = {o.track_id for o in scenes[0].objects if o.is_object}
    for track in sorted(tracks):
        result = interpolate_track(dataset, store, index_of, seq.id, track, poses)
        for frame_id, box in result.boxes.items():
            t = seq.frame(frame_id).index
            obj = _seen(scenes[t]).get(track)
            if obj is None:
                continue
            total += 1
            good += _scored(box, obj, f"{obj.label} {obj.track_id}", misses)
    print(f"  interpolation, keyframes {gap} frames apart (frames {keys}): {good}/{total} = "
          f"{good / max(total, 1):.1%} of the boxes between within 0.3 m and BEV 0.7 (target 95 %)")
    if misses:
        print("    misses (object: frames): " + ", ".join(f"{k}: {v}" for k, v in sorted(misses.items())))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=30)
    args = parser.parse_args()
    scenes, _ = make_drive(n_frames=args.frames)
    with tempfile.TemporaryDirectory() as tmp:
        write_raw_sequence(scenes, Path(tmp) / "data")
        dataset = Dataset.discover(Path(tmp) / "data")
        seq = next(iter(dataset.sequences.values()))
        poses = sequence_poses(seq, Path(tmp) / "cache")
        print(f"tracking on the synthetic street drive ({args.frames} frames, ego 8 m/s, no OXTS), "
              f"objects with >= {MIN_POINTS} points")
        indexes = {}  # each frame's index, built once for all three runs

        def index_of(ref):
            if ref.frame_id not in indexes:
                indexes[ref.frame_id] = read_frame(ref.velodyne).index
            return indexes[ref.frame_id]

        run(scenes, dataset, seq, Path(tmp), poses, index_of)
        run(scenes, dataset, seq, Path(tmp), None, index_of)
        interpolation(scenes, dataset, seq, Path(tmp), poses, index_of)


if __name__ == "__main__":
    main()
