"""Ground removal against Patchwork++ (Lee et al., IROS 2022), the yardstick: time and agreement.

    python bench/ground_vs_patchwork.py [--frames N]

Both run on the same real scans in the same process, one after the other, each frame's median
over 9 runs after 2 warm-up runs (Patchwork++ with its defaults and KITTI's sensor height, one
thread as the machine's benches run).  Printed per data set: the medians of the per-frame
times, their ratio (issue 37's target: ours <= 0.3x Patchwork++'s), and how often the two
agree on a point (the share of points both call ground or both call not ground; Patchwork++
leaves points beyond 80 m and nearer than 2.7 m unlabelled: those count as its not-ground).
Needs ``pip install pypatchworkpp`` (a yardstick only: the tool does not use it).
"""

from __future__ import annotations

import argparse
from collections import defaultdict

import numpy as np
from common import figure, median_ms, real_frames

from latte.dataset import load_points
from latte.ground import segment_ground

SETS = {"object-training": "KITTI object", "argoverse-training": "Argoverse",
        "2011_09_26_drive_unknown_sync": "KITTI raw"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=None, metavar="N", help="the first N frames of each set only")
    args = parser.parse_args()
    try:
        import pypatchworkpp
    except ImportError:
        print("(pypatchworkpp is not installed: pip install pypatchworkpp)")
        return
    params = pypatchworkpp.Parameters()
    params.verbose = False
    patchwork = pypatchworkpp.patchworkpp(params)
    rows: dict[str, list[tuple[float, float, float]]] = defaultdict(list)
    seen: dict[str, int] = defaultdict(int)
    for seq, ref in real_frames():
        name = SETS.get(seq.id, seq.id)
        if args.frames is not None and seen[name] >= args.frames:
            continue
        seen[name] += 1
        points = load_points(ref.velodyne)
        as_double = points.astype(np.float64)
        ours_ms = median_ms(lambda p=points: segment_ground(p), repeat=9, warmup=2)
        theirs_ms = median_ms(lambda p=as_double: patchwork.estimateGround(p), repeat=9, warmup=2)
        ours, _ = segment_ground(points)
        patchwork.estimateGround(as_double)
        theirs = np.zeros(len(points), dtype=bool)
        theirs[np.asarray(patchwork.getGroundIndices(), dtype=np.int64)] = True
        rows[name].append((ours_ms, theirs_ms, float(np.mean(ours == theirs))))
    print("ground removal against Patchwork++, medians on this machine (target: ours <= 0.3x)")
    print(f"  {'data':<14}{'frames':>7}{'ours ms':>10}{'Patchwork++ ms':>16}{'ratio':>8}{'agree':>8}")
    for name, v in rows.items():
        a = np.array(v)
        ours, theirs = float(np.median(a[:, 0])), float(np.median(a[:, 1]))
        print(f"  {name:<14}{len(a):>7}{ours:>10.2f}{theirs:>16.2f}{ours / theirs:>8.2f}{a[:, 2].mean():>8.1%}")
        figure(f"{name}: ours / Patchwork++ time", round(ours / theirs, 3), target=0.3)
        figure(f"{name}: ms ours, Patchwork++; agreement", [round(ours, 3), round(theirs, 3), round(a[:, 2].mean(), 4)])


if __name__ == "__main__":
    main()
