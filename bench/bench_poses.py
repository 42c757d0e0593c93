"""Ego motion without OXTS: KISS-ICP odometry on a synthetic drive and on the real raw drive.

    python bench/bench_poses.py [--frames 30]

Synthetic: the project's street drive (latte.synthetic.make_drive: 8 m/s, slowly turning,
building fronts, parked and moving traffic, no OXTS), written in the KITTI raw layout and
run through latte.tracking.poses exactly as the server does; the error of the last frame's
pose against the truth (targets after 30 frames: translation <= 0.1 m, yaw <= 0.5 degrees).
Real: the shared 30-frame raw drive (no OXTS, no truth): time per frame and distance travelled.
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

import numpy as np
from common import KITTI_DATA

from latte.dataset import Dataset
from latte.synthetic import make_drive, write_raw_sequence
from latte.tracking.poses import odometry_poses


def _yaw(T: np.ndarray) -> float:
    return math.atan2(T[1, 0], T[0, 0])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=30)
    args = parser.parse_args()
    scenes, truth = make_drive(n_frames=args.frames)
    with tempfile.TemporaryDirectory() as tmp:
        write_raw_sequence(scenes, Path(tmp))
        seq = next(iter(Dataset.discover(Path(tmp)).sequences.values()))
        start = time.perf_counter()
        poses = odometry_poses(seq)
        per_frame = (time.perf_counter() - start) / len(seq.frames) * 1000
    last = seq.frames[-1].frame_id
    est, true = poses.poses[last], truth[-1]
    err_t = float(np.linalg.norm(est[:3, 3] - true[:3, 3]))
    err_yaw = abs(math.degrees(math.remainder(_yaw(est) - _yaw(true), 2 * math.pi)))
    travelled = float(np.linalg.norm(true[:3, 3]))
    print(f"synthetic street drive ({args.frames} frames, {travelled:.1f} m, turning "
          f"{math.degrees(_yaw(true)):.1f} deg): last pose off by {err_t:.3f} m (target <= 0.1) and "
          f"{err_yaw:.2f} deg (target <= 0.5); {per_frame:.0f} ms a frame")
    if KITTI_DATA.is_dir():
        seq = Dataset.discover(KITTI_DATA).sequences.get("2011_09_26_drive_unknown_sync")
        if seq is not None:
            start = time.perf_counter()
            real = odometry_poses(seq)
            per_frame = (time.perf_counter() - start) / len(seq.frames) * 1000
            end = real.poses[seq.frames[-1].frame_id]
            print(f"real raw drive ({len(seq.frames)} frames, no OXTS): {per_frame:.0f} ms a frame (reading the "
                  f"scans included), travelled {np.linalg.norm(end[:3, 3]):.2f} m, turned "
                  f"{math.degrees(_yaw(end)):.2f} deg")


if __name__ == "__main__":
    main()
