"""Occlusion levels from the scan's rays against the levels KITTI's annotators gave (issue 34, item 8).

    python bench/occlusion_real.py [--frames N] [--verbose]

For every label of the real KITTI object frames (DontCare left out) the box is read from the label,
its level computed by ``latte.occlusion.RayImage`` from the frame's scan (ground removed), and
compared with the label's ``occluded`` field (0 fully visible, 1 partly, 2 largely occluded, 3
unknown).  Printed per part (tuning, report): the labels, how many levels agree exactly and how many
within one level, the confusion counts (label level -> computed level), and the time a box takes.
Argoverse's labels carry no occlusion (always 0) and are left out.  The thresholds (hidden share
0.1 and 0.5) were set before this bench was run and are not tuned on it.
"""

from __future__ import annotations

import argparse
import time
from collections import Counter, defaultdict

import numpy as np
from common import figure, frames_argument, label_box, labelled_frames

from latte.dataset import load_calibration, load_points
from latte.evaluation import split_of
from latte.frame import prepare_frame
from latte.labels.kitti import read_label_file
from latte.occlusion import RayImage


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    frames_argument(parser)
    parser.add_argument("--verbose", action="store_true", help="print every label's levels")
    args = parser.parse_args()
    confusion: dict[str, Counter] = defaultdict(Counter)
    times = []
    for seq, ref in labelled_frames(args.frames):
        if ref.image is None:  # Argoverse: no camera, no occlusion labels
            continue
        part = split_of(seq.id, ref.frame_id)
        frame = prepare_frame(load_points(ref.velodyne))
        calib = load_calibration(ref)
        rays = RayImage(frame.points, frame.ground)
        for obj in read_label_file(ref.label):
            if obj.type == "DontCare":
                continue
            box = label_box(seq.id, obj, calib)
            start = time.perf_counter()
            seen = rays.occlusion(box)
            times.append(time.perf_counter() - start)
            confusion[part][(obj.occluded, seen.level)] += 1
            if args.verbose:
                print(f"  {part} {ref.frame_id} {obj.type:<10} label {obj.occluded} computed {seen.level} "
                      f"(hidden {seen.share if seen.share is None else round(seen.share, 2)}, {seen.measured} rays)")
    for part in ("tuning", "report"):
        counts = confusion[part]
        n = sum(counts.values())
        if not n:
            continue
        exact = sum(v for (a, b), v in counts.items() if a == b)
        near = sum(v for (a, b), v in counts.items() if abs(a - b) <= 1)
        print(f"{part}: {n} labels, level agrees {exact} ({exact / n:.0%}), within one level {near} ({near / n:.0%})")
        print("  label -> computed: " + ", ".join(f"{a}->{b}: {v}" for (a, b), v in sorted(counts.items())))
        figure(f"{part} exact", round(exact / n, 3))
        figure(f"{part} within one", round(near / n, 3))
    print(f"a box's level: {np.median(times) * 1000:.2f} ms median over {len(times)} boxes")
    figure("ms per box", round(float(np.median(times) * 1000), 2), "ms")


if __name__ == "__main__":
    main()
