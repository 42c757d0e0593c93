"""Pre-labelling throughput: one process vs Ray Data on this machine (`latte prelabel --ray local`).

    python bench/bench_ray.py [--frames 8] [--runs 2] [--workers 2] [--boxes]

A small random-weight Mask R-CNN (the test suite's size: 192-640 px input) over a synthetic
recording, CPU only.  Printed per mode: the wall time of the whole command (median over the
runs), frames a second, and for Ray the fixed cost of starting it and the workers (the
run's time beyond what its frames took at the steady rate).  ``--boxes``: both also propose and
save every frame's boxes (one process after segmenting, Ray on its workers).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import statistics
import tempfile
import time
from pathlib import Path

from common import REPO  # noqa: F401  (puts the repository on the path)

from latte.cli import main as cli
from latte.segmentation.maskrcnn import COCO_CATEGORIES, MaskRCNNConfig, build_maskrcnn, save_checkpoint
from latte.synthetic import make_sequence, write_raw_sequence

SMALL = MaskRCNNConfig(min_size=192, max_size=640, box_detections_per_img=20)


def _recording(root: Path, frames: int) -> Path:
    drive = write_raw_sequence(make_sequence(seed=4, n_frames=frames), root)
    for f in (drive / "instances").glob("*.json"):
        f.unlink()
    return drive


def _run(args: list[str]) -> float:
    start = time.perf_counter()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        code = cli(args)
    if code != 0:
        raise SystemExit(f"latte {' '.join(args)} failed ({code})")
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=8)
    parser.add_argument("--runs", type=int, default=2)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--boxes", action="store_true", help="propose and save every frame's boxes too")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        weights = Path(tmp) / "maskrcnn.pth"
        save_checkpoint(weights, build_maskrcnn(COCO_CATEGORIES, SMALL), COCO_CATEGORIES, SMALL)
        model = ["--maskrcnn-weights", str(weights), "--device", "cpu"]

        def boxes(root: Path) -> list[str]:
            return ["--boxes", "--annotations", str(root / "annotations")] if args.boxes else []

        times = {"one process": [], f"Ray local, {args.workers} workers": [], "Ray, 1 frame": []}
        for run in range(args.runs):
            root = Path(tmp) / f"one{run}"
            _recording(root, args.frames)
            times["one process"].append(_run(["prelabel", "--data", str(root), *model, *boxes(root)]))
            root = Path(tmp) / f"ray{run}"
            _recording(root, args.frames)
            times[f"Ray local, {args.workers} workers"].append(
                _run(["prelabel", "--data", str(root), "--ray", "local", "--workers", str(args.workers), *model,
                      *boxes(root)]))
            root = Path(tmp) / f"ray1-{run}"
            _recording(root, 1)
            times["Ray, 1 frame"].append(
                _run(["prelabel", "--data", str(root), "--ray", "local", "--workers", str(args.workers), *model,
                      *boxes(root)]))
        single = statistics.median(times["one process"])
        ray_total = statistics.median(times[f"Ray local, {args.workers} workers"])
        ray_one = statistics.median(times["Ray, 1 frame"])
        per_frame = (ray_total - ray_one) / max(args.frames - 1, 1)  # the steady rate, start-up aside
        print(f"prelabel of {args.frames} synthetic frames, small random Mask R-CNN on CPU, "
              f"{'with box proposals, ' if args.boxes else ''}medians of {args.runs} runs")
        print(f"  one process             {single:6.1f} s  {args.frames / single:5.2f} frames/s  "
              f"({single / args.frames:.2f} s a frame)")
        print(f"  Ray local, {args.workers} workers    {ray_total:6.1f} s  {args.frames / ray_total:5.2f} frames/s  "
              f"(steady {per_frame:.2f} s a frame; starting Ray and the workers about "
              f"{ray_one - per_frame:.1f} s a run)")


if __name__ == "__main__":
    main()
