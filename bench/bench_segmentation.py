"""Segmentation time per frame on this machine's CPU: Mask R-CNN and the crop classifier.

    python bench/bench_segmentation.py [--runs 3] [--device cpu]

The networks are torchvision's, at torchvision's COCO settings (images resized to min
800 / max 1333), with random weights (none can be downloaded here): the time of the
backbone, RPN and heads does not depend on the weights, but the mask head runs once per
detection, so two figures are printed: no detection kept, and every one of the 100
detections per image kept (the box classifier biased to call everything a car).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import torch
from common import real_frames
from PIL import Image

from latte.segmentation.classifier import CropClassifier, build_inception
from latte.segmentation.maskrcnn import COCO_CATEGORIES, MaskRCNNConfig, MaskRCNNSegmenter, build_maskrcnn


def _median_s(fn, runs: int) -> float:
    fn()  # warm-up: allocator, kernels
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--device", default="cpu")
    args = parser.parse_args()
    image = None
    for _, ref in real_frames():
        if ref.image is not None:
            with Image.open(ref.image) as img:
                image = np.asarray(img.convert("RGB"))
            break
    if image is None:
        image = np.random.default_rng(0).integers(0, 255, (375, 1242, 3), dtype=np.uint8)
        print("(no real KITTI image: a random 1242 x 375 image)")
    torch.manual_seed(0)
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads, device {args.device}, "
          f"image {image.shape[1]} x {image.shape[0]}, median of {args.runs} runs")
    model = build_maskrcnn(COCO_CATEGORIES, MaskRCNNConfig())
    none = MaskRCNNSegmenter(model, COCO_CATEGORIES, 0.85, args.device)
    print(f"  Mask R-CNN, no detection kept        {_median_s(lambda: none.segment(image), args.runs):6.2f} s"
          f"   ({len(none.segment(image))} instances)")
    with torch.no_grad():
        head = model.roi_heads.box_predictor.cls_score
        head.weight.zero_()
        head.bias.zero_()
        head.bias[COCO_CATEGORIES.index("car")] = 20.0
    full = MaskRCNNSegmenter(model, COCO_CATEGORIES, 0.85, args.device)
    print(f"  Mask R-CNN, 100 detections kept      {_median_s(lambda: full.segment(image), args.runs):6.2f} s"
          f"   ({len(full.segment(image))} instances)")
    seed_size = MaskRCNNSegmenter(build_maskrcnn(COCO_CATEGORIES, MaskRCNNConfig(min_size=720, max_size=1280)),
                                  COCO_CATEGORIES, 0.85, args.device)
    print(f"  Mask R-CNN at the seed's 720 / 1280  {_median_s(lambda: seed_size.segment(image), args.runs):6.2f} s")
    classifier = CropClassifier(build_inception(init_weights=True), args.device)
    crop = image[150:250, 500:700]
    ms = _median_s(lambda: classifier.classify(crop), max(args.runs, 10)) * 1000
    print(f"  Inception v3, one crop               {ms:6.0f} ms")


if __name__ == "__main__":
    main()
