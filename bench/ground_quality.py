"""Ground removal quality: why the defaults are what they are.

    python bench/ground_quality.py [--frames N]

Real labelled frames (KITTI's and Argoverse's, its labels lowered as ``common.label_box`` says):
share of label-box points more than 0.3 m above the box bottom kept as non-ground (KITTI's
frames alone held 99.9 %; Argoverse's street, where the seed's start put the plane on a canopy,
pulled it to 88 % before the default checked that start), share of the scan called ground, and
how far (mean) the fitted plane passes from the labelled box bottoms.  Synthetic scenes:
ground F1 against exact truth (must be >= 0.97).  Then the ground boxes stand on
(``FrameIndex.ground_under``: the median of the ground points within a tenth of the
range, 1 to 3 m, the plane where there are too few) against the planes, under the KITTI labels and the raw
reference boxes (tests/fixtures/raw_reference) holding 10 points or more.  Last, the planes
under the labels of every labelled real frame (KITTI, Argoverse, the raw reference), per data set
and part (``effort_real``'s tuning and report parts; Argoverse's labels lowered as there): the
median and 90th percentile of |plane - label bottom| (labels holding 10 points, within 50 m), for
the default and the lowest-point starts (``GroundConfig.seed_points``).  Last, one-click on those
labels (effort_real's counted ones) on the seed's ground unchecked and on the default.

The default starts as the seed does, but where its global plane lies more than 0.6 m over
the one the innermost ring's lowest points give, from the lowest points (on Argoverse's sweeps
it lay 1.1-1.2 m up, on parked cars and canopies; every KITTI scan, raw or object, and every
synthetic scene within 5 cm, so they are fitted as before); "seed's start, unchecked" is the
seed's start everywhere.  The lowest-point start is not the default everywhere: with 4 sectors
it leaves the raw drive's right side 0.3-0.8 m low in frame 10 (the ground under the raw
reference boxes, mean 0.03 -> 0.06 m), with 16 sectors segments in a car's shadow lack points
(synthetic scenes: the ground under a cyclist behind a parked car 0.9 m high), and one-click's
boxes on the raw drive do not survive its few centimetres of difference (a car at 9.5 m in
frame 10 grows 36 points, a pedestrian).
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np
from common import frames_argument, label_box, labelled_frames

from latte.dataset import load_calibration, load_points
from latte.ground import SEED_GROUND_CONFIG, GroundConfig, segment_ground
from latte.labels.kitti import read_label_file
from latte.synthetic import make_scene

CONFIGS = {
    "default": GroundConfig(),
    "seed's start, unchecked": replace(GroundConfig(), lowest_points=0),
    "seed (1 plane, 0.5 m)": SEED_GROUND_CONFIG,
    "1 plane, default thresholds": replace(GroundConfig(), ring_edges=(), sectors=1),
    "ground_threshold 0.20": replace(GroundConfig(), ground_threshold=0.20),
    "ground_threshold 0.25": replace(GroundConfig(), ground_threshold=0.25),
    "fit_threshold 0.20": replace(GroundConfig(), fit_threshold=0.20),
    "rings 12/25/40": replace(GroundConfig(), ring_edges=(12.0, 25.0, 40.0)),
    "8 sectors": replace(GroundConfig(), sectors=8),
    "lowest-point start": replace(GroundConfig(), seed_points=20),
    "lowest-point start, 16 sectors": replace(GroundConfig(), seed_points=20, sectors=16),
    "lowest, 16 sectors, 8000 fitted": replace(GroundConfig(), seed_points=20, sectors=16, max_fit_points=8000),
}
PER_PART = ("default", "seed's start, unchecked", "lowest-point start", "lowest-point start, 16 sectors",
            "lowest, 16 sectors, 8000 fitted")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    frames_argument(parser)
    args = parser.parse_args()
    frames = []
    for seq, ref in labelled_frames(args.frames):  # held in memory: keep N to a few hundred
        calib = load_calibration(ref)
        boxes = [label_box(seq.id, o, calib) for o in read_label_file(ref.label) if not o.is_dontcare]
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
    _per_part(args.frames)
    _oneclick_per_part(args.frames)


def _per_part(limit) -> None:
    from effort_real import frames as labelled

    from latte.ground import fit_ground

    errors: dict[tuple[str, str, str], list[float]] = {}
    for name, part, _, points, labels, _ in labelled(limit):
        near = [lab.box for lab in labels if lab.points >= 10 and np.hypot(*lab.box.center[:2]) <= 50.0]
        if not near:
            continue
        centres = np.array([box.center[:2] for box in near])
        bottoms = np.array([box.bottom_z for box in near])
        for config_name in PER_PART:
            ground = fit_ground(points, CONFIGS[config_name]).ground_z(centres)
            errors.setdefault((name, part, config_name), []).extend(np.abs(ground - bottoms).tolist())
    print(f"{'|plane - label bottom|, m':<34}" + "".join(f"{c[:18]:>22}" for c in PER_PART))
    for name, part in dict.fromkeys((n, p) for n, p, _ in errors):
        cells = []
        for config_name in PER_PART:
            e = errors[(name, part, config_name)]
            cells.append(f"{np.median(e):.3f} / {np.percentile(e, 90):.3f}")
        print(f"{name + ' / ' + part + f' ({len(e)})':<34}" + "".join(f"{c:>22}" for c in cells) + "   (median / p90)")


def _oneclick_per_part(limit) -> None:
    """One-click (``latte.evaluation.click_each``: the non-ground point nearest the label's centre, no
    class given) on effort_real's counted labels, on the seed's ground unchecked and on the default."""
    from collections import defaultdict

    from effort_real import GROUPS
    from effort_real import frames as labelled

    from latte.evaluation import click_each
    from latte.frame import prepare_frame

    grounds = {"seed's start, unchecked": CONFIGS["seed's start, unchecked"], "default": CONFIGS["default"]}
    bev = defaultdict(list)
    for name, part, _, points, labels, in_scope in labelled(limit):
        counted = [lab for lab in labels if lab.counts and in_scope(lab.box)[0]]
        refs = [(lab.kind if lab.kind in GROUPS else lab.group.capitalize(), lab.box) for lab in counted]
        for ground_name, config in grounds.items():
            for lab, outcome in zip(counted, click_each(prepare_frame(points, config).index, points, refs),
                                    strict=True):
                bev[(name, part, lab.group, ground_name)].append(outcome.bev)
    print("one-click BEV IoU, mean (share >= 0.7):  " + "   ".join(f"{g:>26}" for g in grounds))
    for key in dict.fromkeys(k[:3] for k in bev):
        cells = [f"{np.mean(v):.3f} ({np.mean(np.array(v) >= 0.7):.2f})" for v in (bev[(*key, g)] for g in grounds)]
        row = f"{' / '.join(key)} ({len(bev[(*key, 'default')])})"
        print(f"{row:<40}" + "   ".join(f"{c:>26}" for c in cells))


def _under_objects(frames) -> None:
    from common import KITTI_DATA

    from latte.dataset import Dataset
    from latte.evaluation import RAW_REFERENCE, reference_frames
    from latte.frame import prepare_frame

    sets = {"labelled": frames}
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
