"""Ground removal quality: why the defaults are what they are.

    python bench/ground_quality.py [--frames N]

Real KITTI object frames: share of label-box points more than 0.3 m above the box
bottom kept as non-ground (must be >= 98 %), share of the scan called ground, and
how far the fitted plane passes from the labelled box bottoms.  Synthetic scenes:
ground F1 against exact truth (must be >= 0.97).  Then the ground boxes stand on
(``FrameIndex.ground_under``: the median of the ground points within a tenth of the
range, 1 to 3 m, the plane where there are too few) against the planes, under the KITTI labels and the raw
reference boxes (tests/fixtures/raw_reference) holding 10 points or more.
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np
from common import frames_argument, labelled_frames

from latte.dataset import load_calibration, load_points
from latte.ground import SEED_GROUND_CONFIG, GroundConfig, segment_ground
from latte.labels.kitti import object_to_box, read_label_file
from latte.synthetic import make_scene

CONFIGS = {
    "default": GroundConfig(),
    "seed (1 plane, 0.5 m)": SEED_GROUND_CONFIG,
    "1 plane, default thresholds": replace(GroundConfig(), ring_edges=(), sectors=1),
    "ground_threshold 0.20": replace(GroundConfig(), ground_threshold=0.20),
    "ground_threshold 0.25": replace(GroundConfig(), ground_threshold=0.25),
    "fit_threshold 0.20": replace(GroundConfig(), fit_threshold=0.20),
    "rings 12/25/40": replace(GroundConfig(), ring_edges=(12.0, 25.0, 40.0)),
    "8 sectors": replace(GroundConfig(), sectors=8),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    frames_argument(parser)
    args = parser.parse_args()
    frames = []
    for _, ref in labelled_frames(args.frames):  # held in memory: keep N to a few hundred
        calib = load_calibration(ref)
        boxes = [object_to_box(o, calib) for o in read_label_file(ref.label) if not o.is_dontcare]
        frames.append((load_points(ref.velodyne), boxes))
    scenes = [make_scene(seed) for seed in range(6)]
    print(f"{'config':<30}{'kept>0.3m':>10}{'ground':>8}{'|plane-bottom|':>16}{'synthetic F1':>14}")
    for name, config in CONFIGS.items():
        kept = total = 0
        share, errors = [], []
        for points, boxes in frames:
            mask, model = segment_ground(points, config)
            share.append(mask.mean())
            for box in boxes:
                inside = box.contains(points) & (points[:, 2] > box.bottom_z + 0.3)
                total += inside.sum()
                kept += (inside & ~mask).sum()
                errors.append(abs(model.ground_z(np.array([box.center[:2]]))[0] - box.bottom_z))
        f1 = []
        for scene in scenes:
            mask, _ = segment_ground(scene.points, config)
            tp = np.count_nonzero(mask & scene.ground_truth)
            f1.append(2 * tp / (mask.sum() + scene.ground_truth.sum()))
        real = f"{kept / total:>10.4f}{np.mean(share):>8.3f}{np.mean(errors):>10.3f} m   " if frames else " " * 34
        print(f"{name:<30}{real}{np.mean(f1):>10.4f}")
    _under_objects(frames)


def _under_objects(frames) -> None:
    from common import KITTI_DATA

    from latte.dataset import Dataset
    from latte.evaluation import RAW_REFERENCE, reference_frames
    from latte.frame import prepare_frame

    sets = {"KITTI labels": frames}
    sequence = "2011_09_26_drive_unknown_sync"
    if frames and sequence in (found := Dataset.discover(KITTI_DATA).sequences):
        sets["raw reference"] = [(load_points(found[sequence].frame(frame_id).velodyne), [b for _, b in refs])
                                 for frame_id, refs in reference_frames(RAW_REFERENCE / f"{sequence}.json").items()]
    for name, pairs in sets.items():
        local, plane = [], []
        for points, boxes in pairs:
            index = prepare_frame(points).index
            for box in boxes:
                if np.count_nonzero(box.contains(points)) < 10:
                    continue
                centre = np.asarray(box.center[:2])
                local.append(abs(index.ground_under(centre) - box.bottom_z))
                plane.append(abs(index.ground_model.ground_z(centre[None])[0] - box.bottom_z))
        if local:
            print(f"ground under {len(local)} {name} boxes: |ground - bottom| mean {np.mean(local):.3f} m, "
                  f"max {np.max(local):.3f} (the planes: mean {np.mean(plane):.3f}, max {np.max(plane):.3f})")


if __name__ == "__main__":
    main()
