"""The static world labelled once (issue 36, item 6): how a painted stretch carries to its scans.

    python bench/world_labels.py

On the real KITTI raw drive (30 scans, poses from the odometry, no boxes saved), the stretch is put
together as the server does (``latte.world_scans.stretch_world``; timed) and every display point is
painted by a rule that gives neighbouring classes with borders between them (the ground: road within
6 m of the first sensor's track sideways, sidewalk beyond; the rest: building over 2 m above the
ground, vegetation under it, pole where it falls in a 2 m checkerboard's dark squares), at the page's
voxel (auto: about a scan's worth of points) and at 10 cm.  Then each scan
takes the world's labels as the server's first pass does (``WorldLabels.of_scan``; timed), and for its
static points (inside no box, within the world's reach) the bench counts:

* near: the share within 5 cm of an aggregated (display) point (a nearest-neighbour search in the world
  frame, scipy's cKDTree);
* agree: of those, the share whose label is that aggregated point's (target >= 95 %);
* labelled: the share that took a label from the world at all.

Also the world labels file's size once every voxel of the stretch is painted.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
from common import KITTI_DATA, figure
from scipy.spatial import cKDTree

from latte.dataset import Dataset
from latte.frame import read_frame
from latte.settings import Settings
from latte.store import AnnotationStore
from latte.tracking.poses import sequence_poses
from latte.world import static_points
from latte.world_labels import WorldLabels, WorldLabelStore
from latte.world_scans import stretch_frames, stretch_world, world_poses

ROAD, SIDEWALK, BUILDING, VEGETATION, POLE = 40, 48, 50, 70, 80


def _rule(world, to_first: np.ndarray) -> np.ndarray:
    xyz = world.points @ to_first[:3, :3].T + to_first[:3, 3]
    ground_z = np.median(xyz[world.ground, 2]) if world.ground.any() else -1.7
    labels = np.where(np.abs(xyz[:, 1]) < 6, ROAD, SIDEWALK)
    tall = xyz[:, 2] - ground_z > 2.0
    dark = (np.floor(xyz[:, 0] / 2).astype(int) + np.floor(xyz[:, 1] / 2).astype(int)) % 2 == 0
    labels = np.where(world.ground, labels, np.where(tall, BUILDING, np.where(dark, POLE, VEGETATION)))
    return labels.astype(np.uint16)


def _measure(seq, frames, store, poses, settings, factor, tmp: Path) -> None:
    """One display voxel (``factor``; None: the page's budget): put together, painted, carried to the scans."""
    times = []
    for _ in range(3):
        start = time.perf_counter()
        world = stretch_world(seq, frames, store, poses, settings, factor=factor)
        times.append(time.perf_counter() - start)
    cm = f"{world.voxel * 100:.0f} cm"
    print(f"stretch: {len(frames)} scans -> {len(world):,} display points ({world.voxel * 100:.0f} cm), "
          f"{len(world.keys):,} fine voxels; put together in {statistics.median(times) * 1000:.0f} ms median")
    figure(f"stretch put together, {cm}", round(statistics.median(times) * 1000), "ms")
    labels = _rule(world, np.linalg.inv(poses[frames[0]]))
    everything = np.arange(len(world))
    painted = WorldLabels.empty().painted_on(world, everything, labels, np.zeros(len(world), np.uint16))
    worlds = WorldLabelStore(tmp / "annotations")
    saved = worlds.save(seq.id, worlds.load(seq.id).revision, painted)
    size = (tmp / "annotations" / seq.id / "world" / f"{saved.revision}.npz").stat().st_size
    print(f"world labels file, every voxel painted: {size / 1e6:.2f} MB ({len(painted):,} voxels)")
    figure(f"world labels file, {cm}", round(size / 1e6, 2), "MB")
    tree = cKDTree(world.points)
    agree, near, labelled, transfer = [], [], [], []
    for fid in frames:
        scan = read_frame(seq.frame(fid).velodyne, settings.ground, settings.oneclick)
        start = time.perf_counter()
        semantic, _, held = painted.of_scan(scan.points, poses[fid])
        transfer.append(time.perf_counter() - start)
        static = static_points(scan.points, ())
        pose = poses[fid]
        xyz = scan.points[static, :3].astype(np.float64) @ pose[:3, :3].T + pose[:3, 3]
        dist, nearest = tree.query(xyz, distance_upper_bound=0.05)
        close = np.isfinite(dist)
        near.append(close.mean())
        agree.append((semantic[static][close] == labels[nearest[close]]).mean())
        labelled.append(held[static].mean())
    print(f"{'':>12} {'min':>7} {'median':>7}")
    for name, values in (("near", near), ("agree", agree), ("labelled", labelled)):
        print(f"{name:>12} {min(values) * 100:6.1f}% {statistics.median(values) * 100:6.1f}%")
    print(f"transfer to a scan: {statistics.median(transfer) * 1000:.1f} ms median")
    figure(f"agree, worst scan, {cm}", round(min(agree) * 100, 1), "%", 95)
    figure(f"near, median scan, {cm}", round(statistics.median(near) * 100, 1), "%")
    figure(f"labelled, median scan, {cm}", round(statistics.median(labelled) * 100, 1), "%")
    figure(f"transfer to a scan, {cm}", round(statistics.median(transfer) * 1000, 1), "ms")


def main() -> None:
    raw = KITTI_DATA / "kitti" / "raw"
    if not raw.is_dir():
        print(f"(no KITTI raw drive at {raw})")
        return
    dataset = Dataset.discover(raw)
    seq = next(iter(dataset.sequences.values()))
    with tempfile.TemporaryDirectory() as tmp:
        store = AnnotationStore(Path(tmp) / "annotations")
        poses = world_poses(seq, sequence_poses(seq, Path(tmp) / "cache"))
        settings = Settings().for_recording(seq.root)
        _, frames = stretch_frames(seq, poses, seq.frame_ids[0])
        for factor in (None, 2):
            _measure(seq, frames, store, poses, settings, factor, Path(tmp))


if __name__ == "__main__":
    main()
