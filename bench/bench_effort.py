"""An annotator's effort on synthetic sequences: object-frames per correcting action.

    python bench/bench_effort.py [--seeds 1,2,3,4,5,6] [--frames 10]

The protocol: frame 0 starts from the tool's whole-frame proposals (camera masks from
the recording's masks files, as the page's "propose all"); every later frame starts
from the previous frame's corrected boxes tracked into it (as `N` does).  The annotator
then spends one action on each box that is off (centre more than 0.3 m away or BEV IoU
under 0.7 against the truth, or the wrong class), each object missing (one a-click) and
each box extra (one delete), and the frame is saved corrected (naming the boxes deleted, as the
page does: the tool remembers their places).  Objects count when they
leave at least 30 points.  The figure is object-frames per action (LATTE's own level is
about 7; the target is 20).  For comparison the same sequences started with one a-click
per object in frame 0 (no proposals; each click counts as an action).  Six seeds by default:
with three (1-3, the figure up to session 7) one scene's luck moves it by a third.

The last row is the street drive (latte.synthetic.make_drive: the sensor moving at 8 m/s down a
street of building fronts and poles, parked and moving traffic, poses from KISS-ICP odometry as
the server has them without OXTS), the first ``--street-seeds`` seeds (target 10, issue 33).

Tracking proposes the objects that entered a frame (as `N` does in the page); the row "tracking
alone" leaves that out.  Strictly, a box on an object that leaves 1-29 points is extra (and
the annotator deletes it); with KITTI's don't-care rule such an object is neither required nor
an error: a box on it stays and costs nothing, and no box on it costs nothing either.
"""

from __future__ import annotations

import argparse
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np
from common import REPO  # noqa: F401  (puts the repository on the path)
from scipy.optimize import linear_sum_assignment

from latte.annotation import BoxAnnotation
from latte.dataset import Dataset, load_calibration, load_image
from latte.frame import read_frame
from latte.fusion.frame_fusion import FrameFusion
from latte.geometry import bev_iou
from latte.oneclick import NoObjectError, one_click
from latte.proposals import propose
from latte.segmentation.precomputed import instances_path, load_instances
from latte.store import AnnotationStore
from latte.synthetic import make_drive, make_sequence, write_raw_sequence
from latte.tracking.poses import sequence_poses
from latte.tracking.sequence import propagate_frames

MIN_POINTS = 30
MAX_SHIFT = 0.3
MIN_IOU = 0.7
VERBOSE = False


def _truth(scene):
    return [o for o in scene.objects if o.is_object and np.count_nonzero(scene.point_ids == o.id) >= MIN_POINTS]


def _faint(scene):
    """Objects that leave some points, fewer than MIN_POINTS (KITTI's don't-care)."""
    return [o for o in scene.objects if o.is_object and 0 < np.count_nonzero(scene.point_ids == o.id) < MIN_POINTS]


def _actions(boxes: list[BoxAnnotation], truth, faint=()) -> tuple[int, dict[int, int], dict, list[int]]:
    """Actions to make ``boxes`` the truth; the truth object each kept box is (index -> box index),
    and the boxes on ``faint`` objects (don't-care: neither extra nor required)."""
    counts = {"off": 0, "missing": 0, "extra": 0}
    pairs = {}
    if boxes and truth:
        cost = -np.array([[bev_iou(b.box, o.box) for o in truth] for b in boxes])
        pairs = {j: i for i, j in zip(*linear_sum_assignment(cost), strict=True) if -cost[i, j] > 0.1}
    for j, i in pairs.items():
        box, obj = boxes[i].box, truth[j].box
        shift = float(np.hypot(box.center[0] - obj.center[0], box.center[1] - obj.center[1]))
        if shift > MAX_SHIFT or bev_iou(box, obj) < MIN_IOU or boxes[i].label != truth[j].label:
            counts["off"] += 1
    paired = set(pairs.values())
    dontcare = [i for i, b in enumerate(boxes) if i not in paired and any(bev_iou(b.box, o.box) > 0.1 for o in faint)]
    counts["missing"] = len(truth) - len(pairs)
    counts["extra"] = len(boxes) - len(pairs) - len(dontcare)
    return sum(counts.values()), pairs, counts, dontcare


def _proposals(ref):
    """The frame's whole-frame proposals with the camera masks of the recording's masks files."""
    frame = read_frame(ref.velodyne)
    image = load_image(ref.image)
    instances = load_instances(instances_path(ref.velodyne.parents[2], ref.frame_id),
                               (image.shape[1], image.shape[0]))
    fusion = FrameFusion.compute(frame.points, frame.ground, image, load_calibration(ref), instances, "masks")
    return propose(frame.index, fusion)


def _first_frame(ref, scene, start: str) -> list[BoxAnnotation]:
    frame = read_frame(ref.velodyne)
    if start == "proposals":
        return [BoxAnnotation(f"p{k}", p.box, p.label, source="auto") for k, p in enumerate(_proposals(ref))]
    boxes = []  # one a-click per object: on its non-ground point nearest its centre
    for obj in _truth(scene):
        xyz = frame.index.object_xyz
        click = xyz[np.argmin(np.linalg.norm(xyz - np.asarray(obj.box.center), axis=1))]
        try:
            result = one_click(frame.index, click, label=obj.label)  # the camera gives the class
        except NoObjectError:
            continue
        boxes.append(BoxAnnotation(f"c{obj.id}", result.box, obj.label, source="oneclick"))
    return boxes


def run(seed: int, n_frames: int, start: str, tmp: Path, newcomers: bool = True,
        dontcare: bool = False, street: bool = False) -> tuple[int, int, dict]:
    """``street``: the street drive (the sensor moving down a street of facades and poles, poses
    from odometry, as the server has them without OXTS) instead of a still sensor's sequence."""
    scenes = make_drive(seed=seed, n_frames=n_frames)[0] if street else make_sequence(seed=seed, n_frames=n_frames)
    name = f"{start}-{seed}-{newcomers}-{dontcare}-{street}"
    root = tmp / name
    drive = write_raw_sequence(scenes, root, date="2000_01_01", drive=seed)
    dataset = Dataset.discover(root)
    seq = dataset.sequence(drive.name)
    store = AnnotationStore(tmp / f"ann-{name}")
    poses = sequence_poses(seq, tmp / f"cache-{name}") if street else None
    frames_cache = {}

    def index_of(ref):
        if ref.frame_id not in frames_cache:
            frames_cache[ref.frame_id] = read_frame(ref.velodyne).index
        return frames_cache[ref.frame_id]

    total_objects, total_actions, kinds = 0, 0, {"off": 0, "missing": 0, "extra": 0, "clicks": 0}
    next_track = 0
    for t, ref in enumerate(seq.frames):
        if t == 0:
            boxes = _first_frame(ref, scenes[0], start)
        else:
            boxes = propagate_frames(dataset, store, index_of, seq.id, seq.frames[t - 1].frame_id, ref.frame_id,
                                     poses=poses, propose=_proposals if newcomers else None).boxes
        truth = _truth(scenes[t])
        actions, pairs, counts, kept = _actions(boxes, truth, _faint(scenes[t]) if dontcare else ())
        if t == 0 and start == "oneclick":
            actions += len(boxes)  # each of those boxes cost its click
            counts["clicks"] = len(boxes)
        if VERBOSE:
            print(f"    seed {seed} frame {t}: {counts}")
        total_objects += len(truth)
        total_actions += actions
        for k, v in counts.items():
            kinds[k] += v
        corrected = []  # the truth, under the track ids the boxes carried (new objects get new ones)
        for j, obj in enumerate(truth):
            track = boxes[pairs[j]].track_id if j in pairs and boxes[pairs[j]].track_id is not None else None
            if track is None:
                track, next_track = next_track + 1000, next_track + 1
            corrected.append(replace(BoxAnnotation(f"o{obj.id}-{t}", obj.box, obj.label), track_id=track,
                                     verified=True))
        for i in kept:  # boxes on don't-care objects stay as they are
            if boxes[i].track_id is None:
                boxes[i], next_track = replace(boxes[i], track_id=next_track + 1000), next_track + 1
            corrected.append(boxes[i])
        # The boxes deleted (extra) are named in the save, as the page names them: remembered there.
        extra = [b for i, b in enumerate(boxes) if i not in set(pairs.values()) and i not in kept]
        store.save(seq.id, ref.frame_id, 0, corrected, deleted=extra)
    return total_objects, total_actions, kinds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", default="1,2,3,4,5,6")
    parser.add_argument("--frames", type=int, default=10)
    parser.add_argument("--street-seeds", type=int, default=3, help="seeds of the street drive (the first N)")
    parser.add_argument("--verbose", action="store_true", help="the actions of every frame")
    args = parser.parse_args()
    global VERBOSE
    VERBOSE = args.verbose
    seeds = [int(s) for s in args.seeds.split(",")]
    print(f"annotator effort, synthetic sequences (seeds {args.seeds}, {args.frames} frames each), "
          f"objects with >= {MIN_POINTS} points")
    with tempfile.TemporaryDirectory() as tmp:
        for start, name, newcomers, dontcare, street in (
                ("proposals", "proposals in frame 0, then tracking", True, False, False),
                ("proposals", "  the same, KITTI's don't-care (1-29 points)", True, True, False),
                ("proposals", "  the same, strict, tracking alone", False, False, False),
                ("oneclick", "one a-click per object in frame 0, then tracking", True, False, False),
                ("proposals", "street drive (ego moving), proposals, tracking", True, False, True),
                ("proposals", "  the same, strict, tracking alone", False, False, True)):
            objects = actions = 0
            kinds = {"off": 0, "missing": 0, "extra": 0, "clicks": 0}
            for seed in seeds[: args.street_seeds] if street else seeds:
                o, a, k = run(seed, args.frames, start, Path(tmp), newcomers, dontcare, street)
                objects, actions = objects + o, actions + a
                kinds = {key: kinds[key] + k.get(key, 0) for key in kinds}
            per = objects / max(actions, 1)
            print(f"  {name:<52} {objects} object-frames, {actions} actions "
                  f"({kinds['clicks']} clicks, {kinds['off']} off, {kinds['missing']} missing, "
                  f"{kinds['extra']} extra): "
                  f"one action per {per:.1f} object-frames (target {10 if street else 20})")


if __name__ == "__main__":
    main()
