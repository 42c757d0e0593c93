"""Run a Mask R-CNN checkpoint on a folder of images, writing the masked images.

    python -m tools.detection.infer --checkpoint runs/x/last.pth --images photos/ --output masked/ [--min-score 0.85]

For each image: ``OUTPUT/<name>.png`` with every instance at or above ``--min-score``
tinted, boxed and captioned with its class and score, and ``OUTPUT/instances/<name>.json``
(COCO, RLE masks), the format the annotation tool reads as precomputed masks.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from PIL import Image
from tqdm import tqdm

from latte.dataset import load_image
from latte.fusion.render import masked_image
from latte.segmentation.base import DEFAULT_MIN_SCORE
from latte.segmentation.coco import write_instances
from latte.segmentation.maskrcnn import MaskRCNNSegmenter, load_maskrcnn
from latte.segmentation.weights import CheckpointError, WeightsUnavailable

SUFFIXES = (".png", ".jpg", ".jpeg")


def infer_folder(segmenter: MaskRCNNSegmenter, images: Path, output: Path, progress: bool = True) -> dict[str, int]:
    """Segment every image under ``images``; return instances found per image name."""
    paths = sorted(p for p in Path(images).iterdir() if p.suffix.lower() in SUFFIXES)
    if not paths:
        raise ValueError(f"no png or jpg images in {images}")
    (output / "instances").mkdir(parents=True, exist_ok=True)
    found = {}
    for path in tqdm(paths, desc="inference", unit="image", disable=not progress):
        try:
            pixels = load_image(path)
        except OSError as exc:  # PIL's UnidentifiedImageError too
            print(f"  skipped {path}: {exc}", file=sys.stderr)
            continue
        instances = segmenter.segment(pixels)
        Image.fromarray(masked_image(pixels, instances)).save(output / f"{path.stem}.png")
        write_instances(output / "instances" / f"{path.stem}.json", instances, (pixels.shape[1], pixels.shape[0]),
                        path.name, info={"description": f"{segmenter.tag} on {path.name}"})
        found[path.name] = len(instances)
    return found


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m tools.detection.infer", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", type=Path, required=True)
    p.add_argument("--images", type=Path, required=True)
    p.add_argument("--output", type=Path, required=True)
    p.add_argument("--min-score", type=float, default=DEFAULT_MIN_SCORE, help=f"default: {DEFAULT_MIN_SCORE}")
    p.add_argument("--device", help="cpu, cuda or cuda:N (default: CUDA when there is one)")
    args = p.parse_args(argv)
    try:
        segmenter = load_maskrcnn(args.checkpoint, args.min_score, args.device)
        found = infer_folder(segmenter, args.images, args.output)
    except (WeightsUnavailable, CheckpointError, ValueError, OSError) as exc:
        print(f"infer: {exc}", file=sys.stderr)
        return 2
    print(f"{len(found)} images, {sum(found.values())} instances >= {args.min_score} -> {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
