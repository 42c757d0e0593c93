"""Synthetic COCO: composition and COCO JSON time per 640 x 480 image, polygon fidelity.

    python bench/bench_synth_coco.py [--count 30]

Inputs are made here (coloured shapes with alpha, noisy backgrounds, 3 per image at most).
For reference, the per-pixel way of splitting a colour mask (one getpixel per pixel, as
the seed's script does) is timed on one image.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from common import REPO
from PIL import Image

sys.path.insert(0, str(REPO / "tests"))
from synth_inputs import make_cutout, make_inputs  # noqa: E402

from tools.synth_coco.coco_json import (  # noqa: E402
    _polygons,
    create_coco,
    mask_polygons,
    polygons_iou,
    split_colours,
)
from tools.synth_coco.compose import ComposeConfig, compose_dataset  # noqa: E402


def per_pixel_split(path: Path) -> dict:
    """The slow reference: walk every pixel, one sub-mask image per colour."""
    image = Image.open(path).convert("RGB")
    width, height = image.size
    subs: dict = {}
    for x in range(width):
        for y in range(height):
            pixel = image.getpixel((x, y))
            if pixel != (0, 0, 0):
                if pixel not in subs:
                    subs[pixel] = Image.new("1", (width + 2, height + 2))
                subs[pixel].putpixel((x + 1, y + 1), 1)
    return subs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=30)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = make_inputs(Path(tmp) / "in")
        for k in range(2):  # cut-outs of a size that matters at 640 x 480
            make_cutout(root / "foregrounds" / "vehicle" / "truck" / f"big{k}.png", "box", (220, 120), (190, 50, 40))
            make_cutout(root / "foregrounds" / "vehicle" / "rickshaw" / f"big{k}.png", "triangle", (140, 150),
                        (50, 190, 60))
        out = Path(tmp) / "out"
        start = time.perf_counter()
        compose_dataset(root, out, ComposeConfig(count=args.count, seed=0), progress=False)
        compose_s = (time.perf_counter() - start) / args.count
        start = time.perf_counter()
        doc, _ = create_coco(out, progress=False)
        coco_s = (time.perf_counter() - start) / args.count
        vector = []
        for k in range(min(args.count, 10)):
            mask_path = out / "masks" / f"{k:08d}.png"
            t = time.perf_counter()
            with Image.open(mask_path) as image:
                split_colours(np.asarray(image.convert("RGB")))
            vector.append(time.perf_counter() - t)
        t = time.perf_counter()
        per_pixel_split(out / "masks" / "00000000.png")
        loop_s = time.perf_counter() - t
        ious, less = [], 0
        for k in range(args.count):
            with Image.open(out / "masks" / f"{k:08d}.png") as image:
                instances = split_colours(np.asarray(image.convert("RGB"))).values()
            for instance in instances:
                seg, shape = mask_polygons(instance)
                if shape is None:
                    continue
                ious.append(polygons_iou(seg, instance))
                seeds_seg, _ = _polygons(instance, 1.0)
                less += polygons_iou(seeds_seg, instance) < 0.9
    print(f"{args.count} images of 640 x 480, {len(doc['annotations'])} instances")
    print(f"  composition                      {compose_s * 1000:7.1f} ms per image")
    print(f"  COCO JSON (split + polygons)     {coco_s * 1000:7.1f} ms per image")
    print(f"  mask split, vectorised           {statistics.median(vector) * 1000:7.1f} ms per image (median)")
    print(f"  mask split, per pixel (seed way) {loop_s * 1000:7.0f} ms for one image")
    print(f"  polygon IoU with its mask        mean {np.mean(ious):.3f}, min {np.min(ious):.3f}; "
          f"{less} of {len(ious)} needed less than 1 px simplification to stay >= 0.9")


if __name__ == "__main__":
    main()
