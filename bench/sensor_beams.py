"""One-click on real KITTI frames as a sensor with half the beams sees them (issue 37's target).

    python bench/sensor_beams.py [--verbose] [--frames N]

Each labelled KITTI object frame is one-clicked twice: the full scan, and the same scan with
every second ring dropped (``latte.sensor.every_other_ring``: the HDL-64E's rings are stored
one after another), seen as a 32-beam sensor would.  The protocol is ``latte.evaluation``'s: the
non-ground point nearest each label's centre is clicked, no class given; labels with 30 points
or more in the full scan count.  Printed per part (tuning, report) and class: mean BEV IoU full
and half, and their ratio (target >= 0.95 for cars and pedestrians).

Then the synthetic scenes of seeds 0-5 seen by a 32-, a 64- and a 128-beam sensor: one-click's
mean (and least) BEV IoU on the objects holding 40 points or more at 32 beams, and the sure
proposals (score >= 0.5) right at BEV IoU 0.5, per sensor.  Figures also go to
bench/results/sensor_beams.json (as every bench's do).
"""

from __future__ import annotations

import argparse
from collections import defaultdict

import numpy as np
from common import figure, frames_argument, labelled_frames

from latte.dataset import load_calibration, load_points
from latte.evaluation import click_each, matched, split_of
from latte.frame import prepare_frame
from latte.geometry import bev_iou
from latte.labels.kitti import object_to_box, read_label_file
from latte.oneclick import NoObjectError, one_click
from latte.proposals import propose
from latte.sensor import every_other_ring, measure_sensor
from latte.synthetic import LidarConfig, make_scene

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
    _three_sensors()


SENSORS = {32: LidarConfig(beams=32, azimuth_steps=1800), 64: LidarConfig(), 128: LidarConfig(beams=128)}


def _three_sensors() -> None:
    bev: dict[int, list[float]] = defaultdict(list)
    right: dict[int, int] = defaultdict(int)
    for seed in range(6):
        counts = {o.id: int(np.count_nonzero(make_scene(seed, lidar=SENSORS[32]).point_ids == o.id))
                  for o in make_scene(seed, lidar=SENSORS[32]).objects}
        for beams, lidar in SENSORS.items():
            scene = make_scene(seed, lidar=lidar)
            index = prepare_frame(scene.points).index
            for obj in scene.objects:
                if not obj.is_object or counts.get(obj.id, 0) < 40:
                    continue
                xyz = index.object_xyz
                click = xyz[np.argmin(np.linalg.norm(xyz - np.asarray(obj.box.center), axis=1))]
                try:
                    bev[beams].append(bev_iou(one_click(index, click).box, obj.box))
                except NoObjectError:
                    bev[beams].append(0.0)
            sure = [p.box for p in propose(index) if p.score >= 0.5]
            right[beams] += len(matched(sure, [o.box for o in scene.objects if o.is_object]))
    print("synthetic seeds 0-5 seen by three sensors (objects with >= 40 points at 32 beams)")
    print(f"  {'beams':<8}{'n':>4}{'one-click BEV':>15}{'min':>7}{'sure right':>12}")
    for beams in SENSORS:
        v = np.array(bev[beams])
        print(f"  {beams:<8}{len(v):>4}{v.mean():>15.3f}{v.min():>7.2f}{right[beams]:>12}")
        figure(f"synthetic {beams} beams: one-click BEV mean, min; sure proposals right",
               [round(float(v.mean()), 4), round(float(v.min()), 4), right[beams]])


if __name__ == "__main__":
    main()
