"""One-click quality on the real KITTI object labels (and on synthetic truth).

    python bench/oneclick_quality.py [--verbose] [--frames N]

Protocol (the foundation issue's): for each label box, click the non-ground point
nearest its centre; compare the fitted box with the label converted to the LiDAR
frame.  Rows: class (Cars split at 50 points), count, mean BEV IoU, mean 3D IoU.
"""

from __future__ import annotations

import argparse

import numpy as np
from common import frames_argument, label_box, labelled_frames

from latte.dataset import load_calibration, load_points
from latte.evaluation import heading_error
from latte.frame import prepare_frame
from latte.geometry import bev_iou, iou_3d
from latte.labels.kitti import read_label_file
from latte.oneclick import NoObjectError, one_click
from latte.proposals import propose, well_seen
from latte.synthetic import make_scene


def _evaluate(index, boxes_by_class, verbose: bool, where: str, known=None) -> dict[str, list[tuple[float, float]]]:
    """``known``: the frame's vehicle boxes an annotator has (the sure proposals), those touching the
    clicked label's left out: one-click's neighbours (a sparse car takes their heading)."""
    rows: dict[str, list[tuple[float, float]]] = {}
    for key, box, n in boxes_by_class:
        click = index.object_xyz[np.argmin(np.linalg.norm(index.object_xyz - np.asarray(box.center), axis=1))]
        neighbours = [b for b in known if bev_iou(b, box) == 0] if known is not None else ()
        try:
            fitted = one_click(index, click, neighbours=neighbours).box
            scores = (bev_iou(fitted, box), iou_3d(fitted, box), heading_error(fitted.yaw, box.yaw))
            note = f"size {np.round(fitted.size, 2)} yaw {fitted.yaw:+.2f}"
        except NoObjectError as exc:
            scores, note = (0.0, 0.0, 90.0), f"refused: {exc}"
        rows.setdefault(key, []).append(scores)
        if verbose:
            print(f"  {where:>18} {key:<14} {n:5d} pts  bev {scores[0]:.2f}  3d {scores[1]:.2f}  "
                  f"truth size {np.round(box.size, 2)} yaw {box.yaw:+.2f}; {note}")
    return rows


def _print(title: str, rows: dict[str, list[tuple[float, float]]]) -> None:
    print(title)
    print(f"  {'class':<16}{'n':>4}{'BEV IoU':>10}{'3D IoU':>10}{'BEV>=0.7':>10}{'head<=15':>10}")
    for key in sorted(rows):
        v = np.array(rows[key])
        print(f"  {key:<16}{len(v):>4}{v[:, 0].mean():>10.3f}{v[:, 1].mean():>10.3f}"
              f"{(v[:, 0] >= 0.7).mean():>10.0%}{(v[:, 2] <= 15).mean():>10.0%}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--verbose", action="store_true", help="print every box")
    frames_argument(parser)
    args = parser.parse_args()
    rows: dict[str, list] = {}
    known_rows: dict[str, list] = {}
    for seq, ref in labelled_frames(args.frames):
        points = load_points(ref.velodyne)
        calib = load_calibration(ref)
        index = prepare_frame(points).index
        boxes = []
        for obj in read_label_file(ref.label):
            if obj.is_dontcare:
                continue
            box = label_box(seq.id, obj, calib)
            n = int(np.count_nonzero(box.contains(points)))
            key = ("Car >= 50 pts" if n >= 50 else "Car < 50 pts") if obj.type == "Car" else obj.type
            boxes.append((key, box, n))
        for key, scores in _evaluate(index, boxes, args.verbose, f"{seq.id}/{ref.frame_id}").items():
            rows.setdefault(key, []).extend(scores)
        for key, scores in _evaluate(index, boxes, False, "", well_seen(propose(index), index)).items():
            known_rows.setdefault(key, []).extend(scores)
    if rows:
        _print("one-click on real KITTI object labels (issue 13's targets, Cars >= 50 pts: BEV 0.82, 3D 0.70, "
               ">= 85 % at BEV 0.7, >= 90 % heading within 15 deg; Pedestrian and Cyclist BEV 0.65)", rows)
        _print("  the same, the frame's sure vehicle proposals (score >= 0.5, 40 points or more) known: a cluster "
               "of fewer than 40 points takes the way they run where they agree", known_rows)
    syn: dict[str, list] = {}
    for seed in range(6):
        scene = make_scene(seed)
        index = prepare_frame(scene.points).index
        boxes = [(o.label, o.box, int(np.count_nonzero(scene.point_ids == o.id)))
                 for o in scene.objects if o.is_object and np.count_nonzero(scene.point_ids == o.id) >= 30]
        for key, scores in _evaluate(index, boxes, args.verbose, f"synthetic seed {seed}").items():
            syn.setdefault(key, []).extend(scores)
    _print("one-click on synthetic scenes, seeds 0-5, objects with >= 30 points (targets: Car and Van BEV 0.85, "
           "Truck 0.75, Pedestrian 0.6, Cyclist 0.7)", syn)


if __name__ == "__main__":
    main()
