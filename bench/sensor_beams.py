"""One-click on real KITTI frames as a sensor with half the beams sees them (issue 37's target).

    python bench/sensor_beams.py [--verbose] [--frames N]

Each labelled KITTI object frame is one-clicked twice: the full scan, and the same scan with
every second ring dropped (``latte.sensor.every_other_ring``: the HDL-64E's rings are stored
one after another), seen as a 32-beam sensor would.  The protocol is ``latte.evaluation``'s: the
non-ground point nearest each label's centre is clicked, no class given; labels with 30 points
or more in the full scan count.  Printed per part (tuning, report) and class: mean BEV IoU full
and half, and their ratio (target >= 0.95 for cars and pedestrians).  Figures also go to
bench/results/sensor_beams.json (as every bench's do).
"""

from __future__ import annotations

import argparse
from collections import defaultdict

import numpy as np
from common import figure, frames_argument, labelled_frames

from latte.dataset import load_calibration, load_points
from latte.evaluation import click_each, split_of
from latte.frame import prepare_frame
from latte.labels.kitti import object_to_box, read_label_file
from latte.sensor import every_other_ring, measure_sensor

CLASSES = {"Car": "Car", "Van": "Car", "Pedestrian": "Pedestrian", "Cyclist": "Cyclist"}
MIN_POINTS = 30


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--verbose", action="store_true", help="print every box")
    frames_argument(parser)
    args = parser.parse_args()
    rows: dict[tuple[str, str], list[tuple[float, float]]] = defaultdict(list)
    sensors = {}
    for seq, ref in labelled_frames(args.frames):
        if seq.id != "object-training":
            continue  # the ring order is KITTI's
        points = load_points(ref.velodyne)
        calib = load_calibration(ref)
        labels = [(CLASSES[o.type], object_to_box(o, calib)) for o in read_label_file(ref.label) if o.type in CLASSES]
        labels = [(c, b) for c, b in labels if np.count_nonzero(b.contains(points)) >= MIN_POINTS]
        half = every_other_ring(points)
        sensors[ref.frame_id] = {"full": measure_sensor(points).to_json(), "half": measure_sensor(half).to_json()}
        full_out = click_each(prepare_frame(points).index, points, labels)
        half_out = click_each(prepare_frame(half).index, half, labels)
        part = split_of(seq.id, ref.frame_id)
        for (cls, _), a, b in zip(labels, full_out, half_out, strict=True):
            rows[(part, cls)].append((a.bev, b.bev))
            if args.verbose:
                print(f"  {part:>6} {ref.frame_id} {cls:<10} {a.points:5d} -> {b.points:5d} pts  "
                      f"bev {a.bev:.2f} -> {b.bev:.2f}  {b.refused or ''}")
    print("one-click BEV IoU, full scan -> every second ring (target: half keeps >= 95 % for cars and pedestrians)")
    print(f"  {'part':<8}{'class':<12}{'n':>4}{'full':>8}{'half':>8}{'ratio':>8}")
    for (part, cls), v in sorted(rows.items()):
        a = np.array(v)
        full, half = float(a[:, 0].mean()), float(a[:, 1].mean())
        ratio = half / full if full > 0 else float("nan")
        print(f"  {part:<8}{cls:<12}{len(a):>4}{full:>8.3f}{half:>8.3f}{ratio:>8.2f}")
        figure(f"{part}/{cls}: BEV IoU kept through half the beams", round(ratio, 4), target=0.95)
        figure(f"{part}/{cls}: BEV IoU full, half, n", [round(full, 4), round(half, 4), len(a)])
    figure("sensors measured (full, half)", sensors)


if __name__ == "__main__":
    main()
