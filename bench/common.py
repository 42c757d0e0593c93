"""Shared helpers for the benchmarks: where the real data is, timing medians."""

from __future__ import annotations

import os
import statistics
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
KITTI_DATA = Path(os.environ.get("LATTE_KITTI_DATA", REPO.parent / "shared" / "data"))


def median_ms(fn, repeat: int = 30, warmup: int = 3) -> float:
    """Return the median wall time of ``fn()`` in milliseconds."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times) * 1000


def real_frames():
    """Yield (sequence, frame ref) of the real KITTI frames, or nothing when absent."""
    from latte.dataset import Dataset

    if not KITTI_DATA.is_dir():
        print(f"(real KITTI data not found at {KITTI_DATA}; set LATTE_KITTI_DATA)")
        return
    for seq in Dataset.discover(KITTI_DATA).sequences.values():
        for ref in seq.frames:
            yield seq, ref


def labelled_frames(limit: int | None = None):
    """Yield (sequence, frame ref) of the real frames that have KITTI label files, the first ``limit``
    of them (all: None), with a progress bar on stderr where there are many (KITTI's whole object
    training set under ``LATTE_KITTI_DATA`` is 7481 frames)."""
    from tqdm import tqdm

    frames = [(seq, ref) for seq, ref in real_frames() if ref.label is not None]
    frames = frames[:limit] if limit is not None else frames
    yield from tqdm(frames, desc="labelled frames", unit="frame", disable=len(frames) < 50, file=sys.stderr)


def frames_argument(parser) -> None:
    """Add ``--frames N`` (the first N labelled real frames; all by default) to a bench's parser."""
    parser.add_argument("--frames", type=int, default=None, metavar="N",
                        help="measure on the first N labelled real frames only (default: all; the project's data "
                             "has 8, KITTI's object training set 7481: set LATTE_KITTI_DATA to it)")
