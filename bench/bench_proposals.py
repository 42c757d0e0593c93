"""Whole-frame proposals on real KITTI object frames and synthetic scenes: recall, precision, time.

    python bench/bench_proposals.py [--verbose] [--frames N]

Real object frames (no masks files: proposals from the points alone): cars with >= 50
points in the camera's view within 50 m; a car is found by a proposal at BEV IoU >= 0.5
(one to one); precision counts the proposals with score >= 0.5 in the camera's view
within 50 m whose centre's pixel is outside every DontCare region.  Synthetic scenes
(seeds 0-4): with the scenes' camera masks and without.  Time: in-process median per
frame, the frame's index built (warm), as the route runs it.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from common import frames_argument, label_box, labelled_frames
from PIL import Image
from scipy.optimize import linear_sum_assignment

from latte.dataset import load_calibration
from latte.frame import prepare_frame, read_frame
from latte.fusion.frame_fusion import FrameFusion
from latte.geometry import bev_iou
from latte.labels.kitti import read_label_file
from latte.proposals import propose
from latte.segmentation.base import Instance
from latte.synthetic import make_scene

VERBOSE = False
WORDS = {"Car": "car", "Van": "van", "Truck": "truck", "Pedestrian": "person", "Cyclist": "bicycle"}


def _pairs(boxes, truth, min_iou=0.5):
    if not boxes or not truth:
        return []
    cost = -np.array([[bev_iou(b, t) for t in truth] for b in boxes])
    return [(i, j) for i, j in zip(*linear_sum_assignment(cost), strict=True) if -cost[i, j] >= min_iou]


def _timed(fn):
    fn()
    times = []
    for _ in range(5):
        start = time.perf_counter()
        out = fn()
        times.append((time.perf_counter() - start) * 1000)
    return out, statistics.median(times)


def real(limit: int | None = None) -> None:
    found = cars = sure = sure_ok = made = in_view = 0
    times = []
    for seq, ref in labelled_frames(limit):
        frame = read_frame(ref.velodyne)
        calib = load_calibration(ref)
        labels = read_label_file(ref.label)
        dontcare = [o.bbox for o in labels if o.is_dontcare]
        proposals, ms = _timed(lambda f=frame: propose(f.index))
        times.append(ms)

        width, height = Image.open(ref.image).size if ref.image else (1242, 375)  # KITTI's vary a little

        def counted(box, calib=calib, dontcare=dontcare, width=width, height=height) -> bool:
            uv, depth = calib.project_velo(np.array([box.center]))
            u, v = uv[0]
            if not (depth[0] > 0 and 0 <= u < width and 0 <= v < height) or np.hypot(*box.center[:2]) > 50:
                return False
            return not any(l <= u <= r and t <= v <= b for l, t, r, b in dontcare)

        truth = [label_box(seq.id, o, calib) for o in labels if o.type == "Car"]
        truth = [b for b in truth if np.count_nonzero(b.contains(frame.points)) >= 50 and counted(b)]
        mine = [p for p in proposals if counted(p.box)]
        made += len(proposals)
        in_view += len(mine)
        pairs = _pairs([p.box for p in mine], truth)
        found += len(pairs)
        cars += len(truth)
        others = [label_box(seq.id, o, calib) for o in labels if not o.is_dontcare]
        for p in mine:
            if p.score >= 0.5:
                sure += 1
                ok = any(bev_iou(p.box, t) >= 0.5 for t in others)
                sure_ok += ok
                if VERBOSE:
                    print(f"  {ref.frame_id} {p.label or 'no class':<10} score {p.score:.2f} at "
                          f"{np.hypot(*p.box.center[:2]):4.1f} m, size {np.round(p.box.size, 2)}: "
                          f"{'an object' if ok else 'no labelled object'}")
    if cars:
        print(f"real KITTI object frames ({len(times)}), points alone: car recall {found}/{cars} = {found / cars:.2f} "
              f"(target 0.90), precision of score >= 0.5: {sure_ok}/{sure} = {sure_ok / max(sure, 1):.2f} "
              f"(target 0.80), {statistics.median(times):.0f} ms per frame median (target <= 300)")
        print(f"  {made / len(times):.1f} proposals a frame all round, {in_view / len(times):.1f} of them in the "
              "camera's view within 50 m outside DontCare: what an annotator checks")


def synthetic() -> None:
    for masks in (True, False):
        found = objects = made = correct = 0
        times = []
        for seed in range(5):
            scene = make_scene(seed)
            frame = prepare_frame(scene.points)
            fusion = None
            if masks:
                insts = []
                for o in scene.objects:
                    m = scene.masks.get(o.id)
                    if m is not None and o.is_object:
                        ys, xs = np.nonzero(m)
                        insts.append(Instance(m, WORDS[o.label], 1.0, (xs.min(), ys.min(), xs.max(), ys.max())))
                fusion = FrameFusion.compute(scene.points, frame.ground, scene.image, scene.calibration, insts,
                                             "masks")
            proposals, ms = _timed(lambda f=frame, c=fusion: propose(f.index, c))
            times.append(ms)
            truth = [o for o in scene.objects if o.is_object and np.count_nonzero(scene.point_ids == o.id) >= 30]
            pairs = _pairs([p.box for p in proposals], [o.box for o in truth])
            found += len(pairs)
            objects += len(truth)
            made += len(proposals)
            correct += sum(1 for i, j in pairs if proposals[i].label == truth[j].label)
        how = "with camera masks" if masks else "points alone"
        print(f"synthetic scenes (5), {how}: recall {found}/{objects} = {found / objects:.2f} (target 0.95), "
              f"precision {found}/{made} = {found / max(made, 1):.2f} (target 0.90), class right {correct}/{found}, "
              f"{statistics.median(times):.0f} ms per frame median")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--verbose", action="store_true", help="print every real frame's proposal of score >= 0.5")
    frames_argument(parser)
    args = parser.parse_args()
    VERBOSE = args.verbose
    real(args.frames)
    synthetic()
