"""Fusion speed: projection of a real frame's points plus the mask lookup (target <= 5 ms).

    python bench/bench_fusion.py

The masks are the labels' 2D boxes drawn as rectangles (no detector needed).
"""

from __future__ import annotations

import statistics

import numpy as np
from common import median_ms, real_frames
from PIL import Image

from latte.dataset import load_calibration, load_points
from latte.fusion.projection import point_instances, project_points
from latte.labels.kitti import read_label_file
from latte.segmentation.base import Instance


def main() -> None:
    project, lookup = [], []
    for _, ref in real_frames():
        if ref.label is None:
            continue
        points = load_points(ref.velodyne)
        calib = load_calibration(ref)
        with Image.open(ref.image) as image:
            size = image.size
        instances = []
        for obj in read_label_file(ref.label):
            if not obj.is_dontcare:
                mask = np.zeros((size[1], size[0]), dtype=bool)
                left, top, right, bottom = obj.bbox
                mask[int(top):int(np.ceil(bottom)), int(left):int(np.ceil(right))] = True
                instances.append(Instance(mask, obj.type.lower(), 1.0, obj.bbox))
        project.append(median_ms(lambda p=points, c=calib, s=size: project_points(p, c, s)))
        lookup.append(median_ms(lambda p=points, c=calib, s=size, i=instances: point_instances(p, c, s, i)))
    if project:
        print(f"fusion on {len(project)} real KITTI object frames (median of per-frame medians)")
        print(f"  projection alone                     {statistics.median(project):6.2f} ms")
        print(f"  projection + mask lookup + depth     {statistics.median(lookup):6.2f} ms   target <= 5")


if __name__ == "__main__":
    main()
