"""Tracking on the real drive, measured against the hand-checked reference boxes.

    python bench/tracking_real.py

The KITTI raw drive's reference boxes (``tests/fixtures/raw_reference``) are hand-checked in frames
0, 10 and 20; in the frames between, each reference object's box is interpolated in the world frame
(KISS-ICP odometry poses) between its two hand-checked boxes, which holds for this drive's slow,
steady stop-and-go traffic.  The reference rule boxes every vehicle and person within 40 m that the
camera sees and nothing else: a box in the camera's view (any range) on no reference object is false.

An object-frame needs a fix when its box is more than 0.3 m off the reference, under BEV IoU 0.7,
its heading more than 15 degrees off (the direction counts: a box facing backwards is wrong), or
when the object has no box or two.  A box on no reference object is a false box (one action to
delete); one where a deleted box was is "deleted, back".

1. **As an annotator works** (the issue's target): frame 0 is proposed whole ("propose all"), then
   corrected to the reference and verified: the false proposals deleted, the right ones set to the
   reference box.  Then ``N`` four times with "tracking proposes new objects" on: each frame is
   tracked into from the corrected one before it, counted, then corrected and verified the same way.
2. **Uncorrected**: the verified reference frame 0 tracked through frames 1-10, and frame 10
   through 11-20, nothing corrected on the way (``track_through``).
"""

from __future__ import annotations

import argparse
import math
import tempfile
import uuid
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from common import KITTI_DATA, figure

from latte.annotation import BoxAnnotation
from latte.dataset import Dataset, load_calibration
from latte.evaluation import RAW_REFERENCE, reference_frames
from latte.frame import SensorCache
from latte.geometry import Box3D, bev_iou, wrap_angle
from latte.proposals import propose
from latte.store import AnnotationStore
from latte.tracking.ego import transform_box
from latte.tracking.poses import odometry_poses
from latte.tracking.sequence import propagate_frames, track_through

SEQUENCE = "2011_09_26_drive_unknown_sync"
OFF, MIN_IOU, TURN = 0.3, 0.7, math.radians(15)
VERBOSE = False


@dataclass
class Tally:
    objects: int = 0
    fixes: int = 0
    reasons: dict[str, int] = field(default_factory=dict)
    false: int = 0
    deleted_back: int = 0
    duplicates: int = 0

    def add(self, other: Tally) -> None:
        self.objects += other.objects
        self.fixes += other.fixes
        self.false += other.false
        self.deleted_back += other.deleted_back
        self.duplicates += other.duplicates
        for k, n in other.reasons.items():
            self.reasons[k] = self.reasons.get(k, 0) + n

    def line(self) -> str:
        share = 100 * self.fixes / max(self.objects, 1)
        why = ", ".join(f"{n} {k}" for k, n in sorted(self.reasons.items()))
        return (f"{self.fixes}/{self.objects} object-frames need a fix ({share:.1f} %: {why or 'none'}); "
                f"{self.false} false boxes ({self.deleted_back} of them deleted before), {self.duplicates} duplicates")


def interpolated(reference, refs, poses) -> dict[str, dict[int, tuple[str, Box3D]]]:
    """Each frame's reference boxes by track id: hand-checked where they are, else interpolated in
    the world frame between the hand-checked frames around it (objects in both)."""
    ids = [r.frame_id for r in refs]
    checked = sorted(ids.index(f) for f in reference)
    raw = {ids.index(fid): {b.track_id: (b.label, b.box) for b in _reference_annotations(fid)}
           for fid in reference}
    out = {}
    for a, b in zip(checked, checked[1:], strict=False):
        for k in range(a, b + 1):
            if k in raw:
                out[ids[k]] = raw[k]
                continue
            s = (k - a) / (b - a)
            frame = {}
            for tid, (label, box_a) in raw[a].items():
                if tid not in raw[b]:
                    continue
                wa = transform_box(box_a, poses.poses[ids[a]])
                wb = transform_box(raw[b][tid][1], poses.poses[ids[b]])
                centre = tuple((1 - s) * np.asarray(wa.center) + s * np.asarray(wb.center))
                yaw = wa.yaw + s * wrap_angle(wb.yaw - wa.yaw)
                world = Box3D(centre, box_a.size, yaw)
                frame[tid] = (label, transform_box(world, np.linalg.inv(poses.poses[ids[k]])))
            out[ids[k]] = frame
    return out


def _reference_annotations(frame_id: str) -> list[BoxAnnotation]:
    import json
    doc = json.loads((RAW_REFERENCE / f"{SEQUENCE}.json").read_text())
    return [BoxAnnotation.from_json(b) for b in doc["frames"][frame_id]["boxes"]]


def _in_scope(calib):
    width, height = calib.image_size or (1242, 375)

    def in_scope(box: Box3D) -> bool:
        uv, depth = calib.project_velo(np.array([box.center]))
        return bool(depth[0] > 0 and 0 <= uv[0][0] < width and 0 <= uv[0][1] < height)

    return in_scope


def count(boxes: list[BoxAnnotation], truth: dict[int, tuple[str, Box3D]], in_scope,
          deleted: list[Box3D]) -> tuple[Tally, dict[int, BoxAnnotation], list[BoxAnnotation], set[str]]:
    """Tally one frame; also which box is each reference object's, which boxes are false, and the ids
    of the boxes the annotator deletes (the false ones and second boxes of an object)."""
    tally = Tally()
    shown = [b for b in boxes if in_scope(b.box) or any(bev_iou(b.box, t[1]) >= 0.1 for t in truth.values())]
    pairs = sorted(((bev_iou(b.box, t[1]), i, tid) for i, b in enumerate(shown) for tid, t in truth.items()),
                   reverse=True)
    mine: dict[int, BoxAnnotation] = {}
    used: set[int] = set()
    for iou, i, tid in pairs:
        if iou < 0.1 or i in used or tid in mine:
            continue
        mine[tid] = shown[i]
        used.add(i)
    false = []
    dropped = set()
    for i, b in enumerate(shown):
        if i in used:
            continue
        dropped.add(b.id)
        if any(bev_iou(b.box, t[1]) >= 0.1 for t in truth.values()):
            tally.duplicates += 1
        else:
            false.append(b)
            tally.false += 1
            tally.deleted_back += any(bev_iou(b.box, d) >= 0.1 for d in deleted)

    def reason(key):
        tally.reasons[key] = tally.reasons.get(key, 0) + 1

    for tid, (_, box) in truth.items():
        tally.objects += 1
        b = mine.get(tid)
        if b is None:
            tally.fixes += 1
            reason("missing")
            continue
        why = ("off" if math.dist(b.box.center[:2], box.center[:2]) > OFF else
               "turned" if abs(wrap_angle(b.box.yaw - box.yaw)) > TURN else
               "loose" if bev_iou(b.box, box) < MIN_IOU else None)
        if why:
            tally.fixes += 1
            reason(why)
            if VERBOSE:
                print(f"    track {tid}: {why}, {math.dist(b.box.center[:2], box.center[:2]):.2f} m, "
                      f"{math.degrees(wrap_angle(b.box.yaw - box.yaw)):.0f} deg, BEV {bev_iou(b.box, box):.2f}")
    tally.fixes += tally.duplicates
    return tally, mine, false, dropped


def corrected(boxes: list[BoxAnnotation], truth, mine: dict[int, BoxAnnotation], dropped: set[str],
              store: AnnotationStore, seq_id: str) -> list[BoxAnnotation]:
    """The frame as the annotator leaves it: every reference object's box set to the reference and
    verified (its track id kept where the box had one), false and second boxes deleted; boxes out of
    the reference's scope stay as they are."""
    out = []
    for tid, (label, box) in truth.items():
        b = mine.get(tid)
        if b is None:
            [t] = store.allocate_track_ids(seq_id)
            out.append(BoxAnnotation(f"fix-{uuid.uuid4().hex[:8]}", box, label, track_id=t, verified=True))
        else:
            out.append(replace(b, box=box, label=label, verified=True, attributes={}))
    taken = {b.id for b in mine.values()} | dropped
    return out + [b for b in boxes if b.id not in taken]


def as_tried(dataset, seq, refs, truth, frames_of, poses, scopes, steps: int) -> Tally:
    with tempfile.TemporaryDirectory() as tmp:
        store = AnnotationStore(Path(tmp))
        first = refs[0]
        index0 = frames_of(first).index
        proposals = propose(index0)
        tids = store.allocate_track_ids(seq.id, len(proposals))
        machine = [BoxAnnotation(f"p{t}", p.box, p.label, track_id=t, source="auto") for t, p in zip(tids, proposals,
                                                                                                     strict=True)]
        store.save(seq.id, first.frame_id, 0, machine)
        tally, mine, false, dropped = count(machine, truth[first.frame_id], scopes[first.frame_id], [])
        print(f"  frame {first.frame_id[-2:]} proposed whole: {tally.line()}")
        deleted = [(first.frame_id, b.box) for b in false]
        fixed = corrected(machine, truth[first.frame_id], mine, dropped, store, seq.id)
        store.save(seq.id, first.frame_id, 1, fixed)
        total = Tally()

        def propose_of(ref):
            return propose(frames_of(ref).index)

        for k in range(1, steps + 1):
            src, dst = refs[k - 1], refs[k]
            result = propagate_frames(dataset, store, lambda r: frames_of(r).index, seq.id, src.frame_id,
                                      dst.frame_id, poses=poses, propose=propose_of)
            here = [transform_box(box, np.linalg.inv(poses.poses[dst.frame_id]) @ poses.poses[f])
                    for f, box in deleted]
            tally, mine, false, dropped = count(result.boxes, truth[dst.frame_id], scopes[dst.frame_id], here)
            print(f"  N into frame {dst.frame_id[-2:]}: {tally.line()}")
            total.add(tally)
            revision = store.load(seq.id, dst.frame_id).revision
            saved = store.save(seq.id, dst.frame_id, revision, result.boxes)
            deleted += [(dst.frame_id, b.box) for b in false]
            store.save(seq.id, dst.frame_id, saved.revision,
                       corrected(result.boxes, truth[dst.frame_id], mine, dropped, store, seq.id))
        return total


def uncorrected(dataset, seq, refs, truth, frames_of, poses, scopes, start: int, end: int) -> Tally:
    with tempfile.TemporaryDirectory() as tmp:
        store = AnnotationStore(Path(tmp))
        fid = refs[start].frame_id
        boxes = [replace(b, verified=True) for b in _reference_annotations(fid)]
        store.save(seq.id, fid, 0, boxes)
        track_through(dataset, store, lambda r: frames_of(r).index, seq.id, fid, end - start, poses=poses)
        total = Tally()
        for k in range(start + 1, end + 1):
            f = refs[k].frame_id
            tally, *_ = count(list(store.load(seq.id, f).boxes), truth[f], scopes[f], [])
            if VERBOSE:
                print(f"   frame {f[-2:]}: {tally.line()}")
            total.add(tally)
        return total


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=4, help="N presses after frame 0 (default 4)")
    parser.add_argument("--verbose", action="store_true", help="name each object-frame that needs a fix")
    args = parser.parse_args()
    global VERBOSE
    VERBOSE = args.verbose
    dataset = Dataset.discover(KITTI_DATA)
    if SEQUENCE not in dataset.sequences:
        print(f"no {SEQUENCE} under {KITTI_DATA}: nothing measured")
        return
    seq = dataset.sequence(SEQUENCE)
    refs = list(seq.frames)
    sensors = SensorCache()
    cache = {}

    def frames_of(ref):
        if ref.frame_id not in cache:
            cache[ref.frame_id] = sensors.read(ref)
        return cache[ref.frame_id]

    poses = odometry_poses(seq)
    truth = interpolated(reference_frames(RAW_REFERENCE / f"{SEQUENCE}.json"), refs[:21], poses)
    scopes = {r.frame_id: _in_scope(load_calibration(r)) for r in refs[:21]}
    print(f"real drive {SEQUENCE}: reference boxes hand-checked in frames 0, 10, 20, interpolated between")
    print(f"1. as an annotator works: frame 0 proposed and corrected, then N {args.steps} times "
          "(proposing new objects)")
    tried = as_tried(dataset, seq, refs, truth, frames_of, poses, scopes, args.steps)
    print(f"  frames 1-{args.steps}: {tried.line()}   target <= 5 %, 0 deleted back, 0 duplicates")
    figure("as_tried_fix_share", round(100 * tried.fixes / max(tried.objects, 1), 1), "%", 5)
    figure("as_tried_deleted_back", tried.deleted_back, None, 0)
    figure("as_tried_duplicates", tried.duplicates, None, 0)
    figure("as_tried_false", tried.false)
    print("2. uncorrected, from a verified reference frame")
    for a, b in ((0, 10), (10, 20)):
        t = uncorrected(dataset, seq, refs, truth, frames_of, poses, scopes, a, b)
        print(f"  frame {a} through {a + 1}-{b}: {t.line()}")
        figure(f"uncorrected_{a}_{b}_fix_share", round(100 * t.fixes / max(t.objects, 1), 1), "%")


if __name__ == "__main__":
    main()
