"""Mask R-CNN retraining on this machine's CPU: step time and the loss over a short run.

    python bench/bench_retraining.py [--steps 10] [--size 96,128]

Composes 20 synthetic images (tests/synth_inputs.py shapes), builds their COCO JSON and
trains from scratch for one heads epoch and one all-layers epoch of ``--steps`` steps, at
the given min / max image sizes (the seed's 480,640 is the tool's default: try it with
``--size 480,640``), then times inference per image on the trained checkpoint.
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

sys.path.insert(0, str(REPO / "tests"))
from synth_inputs import make_inputs  # noqa: E402

from latte.segmentation.maskrcnn import load_maskrcnn  # noqa: E402
from tools.detection.data import CocoInstances  # noqa: E402
from tools.detection.train import TrainConfig, train  # noqa: E402
from tools.synth_coco.coco_json import main as coco_main  # noqa: E402
from tools.synth_coco.compose import ComposeConfig, compose_dataset  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--size", default="96,128", help="min,max image size")
    args = parser.parse_args()
    min_size, max_size = (int(v) for v in args.size.split(","))
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        compose_dataset(make_inputs(root / "in"), root / "set",
                        ComposeConfig(count=20, width=max_size, height=max_size * 3 // 4, seed=2), progress=False)
        coco_main(["--dataset", str(root / "set")])
        data = root / "set"
        config = TrainConfig(train_images=data / "images", train_annotations=data / "coco_instances.json",
                             output=root / "run", start="scratch", epochs_heads=1, epochs_all=1, lr=0.01,
                             min_size=min_size, max_size=max_size, steps_per_epoch=args.steps, device="cpu",
                             progress=False, tensorboard=False)
        start = time.perf_counter()
        result = train(config)
        seconds = time.perf_counter() - start
        losses = result.step_losses
        segmenter = load_maskrcnn(result.checkpoint, min_score=0.85, device="cpu")
        sample, _ = CocoInstances(data / "images", data / "coco_instances.json")[0]
        image = (sample.permute(1, 2, 0).numpy() * 255).astype(np.uint8)
        segmenter.segment(image)
        times = []
        for _ in range(5):
            t = time.perf_counter()
            segmenter.segment(image)
            times.append(time.perf_counter() - t)
    n = len(losses)
    print(f"scratch start, images {max_size} x {max_size * 3 // 4} resized to {min_size} / {max_size}, {n} steps")
    print(f"  training, heads + all, incl. checkpoints  {seconds / n:6.2f} s per step ({seconds:.0f} s)")
    print(f"  loss, mean of the first 5 steps           {np.mean(losses[:5]):6.2f}")
    print(f"  loss, mean of the last 5 steps            {np.mean(losses[-5:]):6.2f}")
    print(f"  inference on the checkpoint               {statistics.median(times) * 1000:6.0f} ms per image")


if __name__ == "__main__":
    main()
