"""Commands on recordings in time: ``latte poses`` (odometry) and ``latte track``."""

from __future__ import annotations

import argparse
import sys

import numpy as np


def cmd_poses(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from latte.dataset import Dataset
    from latte.tracking.poses import cached_poses, oxts_poses, sequence_poses

    dataset = Dataset.discover(args.data)
    wanted = args.sequence or list(dataset.sequences)
    sequences = [dataset.sequence(s) for s in wanted]  # unknown ids fail before any work
    cache = args.annotations / ".cache"  # where the server keeps them too
    for seq in sequences:
        if not seq.is_sequence:
            print(f"{seq.id}: a set of unrelated frames, no poses")
            continue
        if oxts_poses(seq) is not None:
            print(f"{seq.id}: OXTS poses, nothing to compute")
            continue
        if cached_poses(cache, seq) is not None:
            print(f"{seq.id}: odometry already computed")
            continue
        with tqdm(total=len(seq.frames), desc=seq.id, unit="frame") as bar:
            def step(done: int, total: int, bar=bar) -> None:
                bar.update(done - bar.n)

            try:
                poses = sequence_poses(seq, cache, step)
            except KeyboardInterrupt:
                print(f"\ninterrupted: {seq.id} not saved (odometry runs over the whole sequence)", file=sys.stderr)
                return 130
        end = poses.poses[seq.frames[-1].frame_id]
        print(f"{seq.id}: {len(poses.poses)} poses, {float(np.linalg.norm(end[:3, 3])):.1f} m travelled, "
              f"saved under {cache / 'poses'}")
    return 0


def cmd_track(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from latte.dataset import Dataset
    from latte.frame import SensorCache
    from latte.settings import load_settings
    from latte.store import AnnotationStore
    from latte.tracking.poses import sequence_poses
    from latte.tracking.sequence import track_through

    dataset = Dataset.discover(args.data)
    seq = dataset.sequence(args.sequence)
    seq.frame(args.from_frame)  # an unknown frame fails before any work
    settings = load_settings(args.config).for_recording(seq.root)
    if not seq.is_sequence:
        raise ValueError(f"{seq.id} is a set of unrelated frames: nothing is tracked between them")
    with tqdm(total=len(seq.frames), desc="poses", unit="frame", leave=False) as bar:
        poses = sequence_poses(seq, args.annotations / ".cache", lambda done, _total: bar.update(done - bar.n))
    with tqdm(total=args.frames, desc=f"tracking from {args.from_frame}", unit="frame") as bar:
        sensors = SensorCache()  # the recording's sensor, measured once
        result = track_through(dataset, AnnotationStore(args.annotations),
                               lambda r: sensors.read(r, settings.ground, settings.oneclick).index,
                               seq.id, args.from_frame, args.frames, -1 if args.backward else 1,
                               set(args.track) if args.track else None, poses,
                               lambda done, _total: bar.update(done - bar.n), config=settings.tracking)
    for tid, frame in sorted(result.lost.items()):
        print(f"  track {tid} lost at {frame} (its predicted box is saved there; check it)")
    for note in result.notes:
        print(f"  {note}")
    print(f"{seq.id}: {len(result.frames)} frame(s) saved ({poses.source} poses), {len(result.lost)} track(s) lost")
    return 0
