"""One-click and proposals on dense real traffic: the hand-checked boxes of raw frames 0, 10, 20.

    python bench/bench_raw_reference.py [--verbose]

Reference: tests/fixtures/raw_reference (how it was made: its README).  One-click clicks the
non-ground point nearest each reference centre; proposals (points alone: the drive has no
masks files) are matched one to one at BEV IoU >= 0.5.  Targets (issue 13): >= 80 % of
vehicles at BEV >= 0.7, no truck refused, class right for >= 90 %, proposal recall >= 0.85.
"""

from __future__ import annotations

import argparse

import numpy as np
from common import KITTI_DATA

from latte.dataset import Dataset, load_calibration, load_points
from latte.evaluation import RAW_REFERENCE, VEHICLES, click_each, matched, reference_frames
from latte.frame import prepare_frame
from latte.geometry import bev_iou
from latte.proposals import propose, well_seen

SEQUENCE = "2011_09_26_drive_unknown_sync"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--verbose", action="store_true", help="print every box")
    args = parser.parse_args()
    if not KITTI_DATA.is_dir():
        print(f"(real KITTI data not found at {KITTI_DATA}; set LATTE_KITTI_DATA)")
        return
    seq = Dataset.discover(KITTI_DATA).sequences[SEQUENCE]
    outcomes, known, found, total, sure, sure_ok = [], [], 0, 0, 0, 0
    for frame_id, refs in reference_frames(RAW_REFERENCE / f"{SEQUENCE}.json").items():
        points = load_points(seq.frame(frame_id).velodyne)
        index = prepare_frame(points).index
        rows = click_each(index, points, refs)
        outcomes += rows
        proposals = propose(index)
        known_rows = click_each(index, points, refs, well_seen(proposals, index))
        known += known_rows
        pairs = matched([p.box for p in proposals], [b for _, b in refs])
        found += len(pairs)
        total += len(refs)
        calib = load_calibration(seq.frame(frame_id))
        for p in proposals:
            uv, depth = calib.project_velo(np.array([p.box.center]))
            u, v = uv[0]
            seen = depth[0] > 0 and 0 <= u < calib.image_size[0] and 0 <= v < calib.image_size[1]
            if p.score >= 0.5 and seen and np.hypot(*p.box.center[:2]) <= 40:
                sure += 1
                sure_ok += any(bev_iou(p.box, b) >= 0.5 for _, b in refs)
        if args.verbose:
            for (label, box), r in zip(refs, rows, strict=True):
                print(f"  {frame_id} {label:<6} {r.points:5d} pts at {np.hypot(*box.center[:2]):4.1f} m  "
                      f"bev {r.bev:.2f}  3d {r.iou3d:.2f}  heading {r.heading:4.1f} deg  "
                      f"fit as {r.shape_class}{'  refused: ' + r.refused if r.refused else ''}")
            print(f"  {frame_id}: proposals {len(proposals)}, reference boxes found {len(pairs)}/{len(refs)}")
    vehicles = [r for r in outcomes if r.label in VEHICLES]
    good = sum(r.bev >= 0.7 for r in vehicles)
    refused_trucks = sum(r.refused is not None for r in vehicles if r.label == "Truck")
    right = sum(r.shape_class == r.label for r in vehicles)
    print(f"raw reference frames (3, {len(outcomes)} boxes): one-click vehicles at BEV >= 0.7: {good}/{len(vehicles)} "
          f"= {good / len(vehicles):.2f} (target 0.80); trucks refused {refused_trucks} (target 0); "
          f"class right {right}/{len(vehicles)} = {right / len(vehicles):.2f} (target 0.90); mean BEV "
          f"{np.mean([r.bev for r in vehicles]):.3f}")
    cars = [r for r in known if r.label in VEHICLES]
    print(f"  the same, the frame's sure vehicle proposals of 40 points or more known (a sparser cluster takes "
          f"the way they run): at BEV >= 0.7 {sum(r.bev >= 0.7 for r in cars)}/{len(cars)}, class right "
          f"{sum(r.shape_class == r.label for r in cars)}/{len(cars)}, mean BEV {np.mean([r.bev for r in cars]):.3f}")
    print(f"  proposals, points alone: recall {found}/{total} = {found / total:.2f} (target 0.85); precision of "
          f"score >= 0.5 in the camera's view within 40 m: {sure_ok}/{sure} = {sure_ok / max(sure, 1):.2f}")


if __name__ == "__main__":
    main()
