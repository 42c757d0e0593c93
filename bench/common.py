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
