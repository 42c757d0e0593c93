"""A sequence's sensor poses ``T_world_velo``: from OXTS where the drive has it, else LiDAR odometry.

Odometry is KISS-ICP (Vizzo et al., RA-L 2023) run over the sequence's scans in order, on
their non-ground points (the ground's rings move with the sensor and, on a level road, say
"no motion"): the first frame's LiDAR frame is the world.  It is computed once per sequence and kept on
disk (``<cache>/poses/<sequence>.json``, written atomically) with a fingerprint of the
frames (names, sizes, modification times): a changed or added scan recomputes it.
OXTS always wins where every frame has a packet and the IMU calibration is there.
"""

from __future__ import annotations

import hashlib
import json
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from latte.atomic import atomic_write
from latte.calibration import read_rigid_transform
from latte.dataset import DatasetError, FrameRef, Sequence, load_points
from latte.ground import segment_ground
from latte.tracking.ego import read_oxts, velo_poses

POSES_VERSION = 1


@dataclass(frozen=True)
class SequencePoses:
    """``poses``: frame id -> (4, 4) ``T_world_velo``; ``source`` "oxts" or "odometry".  ``gaps``:
    frame id -> why that frame has no pose (its scan could not be read); odometry goes on past it."""

    source: str
    poses: dict[str, np.ndarray]
    gaps: dict[str, str] = field(default_factory=dict)

    def to_json(self) -> dict:
        return {"source": self.source,
                "poses": {fid: [float(v) for v in pose.reshape(-1)] for fid, pose in self.poses.items()},
                "gaps": dict(self.gaps)}

    def missing(self, frame_ids) -> list[str]:
        """Those of ``frame_ids`` that have no pose."""
        return [f for f in frame_ids if f not in self.poses]


def fingerprint(seq: Sequence) -> str:
    """A digest of the sequence's scans (names, sizes, modification times; a missing scan counts too)."""
    digest = hashlib.sha256()
    for ref in seq.frames:
        try:
            stat = ref.velodyne.stat()
            digest.update(f"{ref.frame_id}:{stat.st_size}:{stat.st_mtime_ns};".encode())
        except OSError:
            digest.update(f"{ref.frame_id}:missing;".encode())
    return digest.hexdigest()


def ego_poses(seq: Sequence, refs: list[FrameRef]) -> dict[int, np.ndarray] | None:
    """``T_world_velo`` per frame index where every frame has OXTS and the IMU calibration exists."""
    if not refs or any(r.oxts is None for r in refs) or not refs[0].calib:
        return None
    imu = refs[0].calib[0].parent / "calib_imu_to_velo.txt"
    if not imu.is_file():
        return None
    try:
        first = read_oxts(seq.frames[0].oxts) if seq.frames[0].oxts else read_oxts(refs[0].oxts)
        packets = [first] + [read_oxts(r.oxts) for r in refs]
        poses = velo_poses(packets, read_rigid_transform(imu))[1:]  # T_velo_imu
    except (OSError, ValueError):  # CalibrationError is a ValueError
        return None
    return {r.index: pose for r, pose in zip(refs, poses, strict=True)}


def oxts_poses(seq: Sequence) -> SequencePoses | None:
    """The drive's OXTS poses, or None where a frame lacks its packet or the IMU calibration is missing."""
    poses = ego_poses(seq, list(seq.frames))
    if poses is None:
        return None
    return SequencePoses("oxts", {ref.frame_id: poses[ref.index] for ref in seq.frames})


def odometry_poses(seq: Sequence, progress: Callable[[int, int], None] | None = None,
                   max_range: float = 100.0) -> SequencePoses:
    """KISS-ICP over the sequence's scans in order; ``progress(done, total)`` after each frame.  A scan
    that cannot be read (truncated, missing) is left out: its frame has no pose (``gaps`` says why)
    and registration goes on with the next scan."""
    from kiss_icp.config import load_config
    from kiss_icp.kiss_icp import KissICP

    config = load_config(None)
    config.data.deskew = False  # KITTI-style scans carry no per-point time
    config.data.max_range = max_range
    config.mapping.voxel_size = max_range / 100.0  # KISS-ICP's own default rule
    odometry = KissICP(config)
    poses: dict[str, np.ndarray] = {}
    gaps: dict[str, str] = {}
    total = len(seq.frames)
    for k, ref in enumerate(seq.frames):
        try:
            points = load_points(ref.velodyne)
        except DatasetError as exc:
            gaps[ref.frame_id] = str(exc)
            if progress is not None:
                progress(k + 1, total)
            continue
        ground, _ = segment_ground(points)
        # The ground's rings move with the sensor: on a level road they match best at no motion at
        # all, so registration uses the rest of the scan (walls, poles, parked cars).
        odometry.register_frame(np.asarray(points[~ground, :3], dtype=np.float64), np.empty((0,)))
        poses[ref.frame_id] = np.array(odometry.last_pose, dtype=np.float64)
        if progress is not None:
            progress(k + 1, total)
    if not poses:
        raise ValueError(f"no scan of {seq.id} could be read: {next(iter(gaps.values()), 'no frames')}")
    return SequencePoses("odometry", poses, gaps)


def cache_path(cache_dir: Path, seq: Sequence) -> Path:
    return Path(cache_dir) / "poses" / f"{seq.id}.json"


def cached_poses(cache_dir: Path, seq: Sequence) -> SequencePoses | None:
    """The odometry poses on disk for the sequence as it is now, or None (absent, stale or unreadable)."""
    path = cache_path(cache_dir, seq)
    try:
        doc = json.loads(path.read_text())
        if doc.get("version") != POSES_VERSION or doc.get("fingerprint") != fingerprint(seq):
            return None
        poses = {fid: np.asarray(v, dtype=np.float64).reshape(4, 4) for fid, v in doc["poses"].items()}
        gaps = {str(k): str(v) for k, v in doc.get("gaps", {}).items()}
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None
    if set(poses) | set(gaps) != {ref.frame_id for ref in seq.frames}:
        return None
    return SequencePoses(doc.get("source", "odometry"), poses, gaps)


def save_poses(cache_dir: Path, seq: Sequence, poses: SequencePoses) -> None:
    path = cache_path(cache_dir, seq)
    path.parent.mkdir(parents=True, exist_ok=True)
    doc = {"version": POSES_VERSION, "fingerprint": fingerprint(seq), **poses.to_json()}
    atomic_write(path, json.dumps(doc).encode())


def sequence_poses(seq: Sequence, cache_dir: Path | None,
                   progress: Callable[[int, int], None] | None = None) -> SequencePoses:
    """OXTS where there is, else the cached odometry, else odometry computed now (and cached)."""
    if not seq.is_sequence:
        raise ValueError(f"{seq.id} is a set of unrelated frames, not a sequence: it has no poses")
    oxts = oxts_poses(seq)
    if oxts is not None:
        return oxts
    if cache_dir is not None:
        cached = cached_poses(cache_dir, seq)
        if cached is not None:
            return cached
    poses = odometry_poses(seq, progress)
    if cache_dir is not None:
        save_poses(cache_dir, seq, poses)
    return poses


class PoseJobs:
    """Odometry computed in the background, one job per sequence at a time (the server's).

    ``get`` answers the poses when they are known (OXTS, or odometry on disk) and otherwise
    starts the job (once) and answers its progress ``(done, total)``.
    """

    def __init__(self, cache_dir: Path):
        self.cache_dir = Path(cache_dir)
        self.lock = threading.Lock()
        self.progress: dict[str, tuple[int, int]] = {}
        self.errors: dict[str, tuple[str, str]] = {}  # sequence -> (its scans' fingerprint, why it failed)
        # Once found, a sequence's poses are kept for the server's life, as its frames are (the
        # dataset is read once): no request pays for reading every OXTS packet or stat-ing every scan.
        self.known: dict[str, SequencePoses] = {}

    def ready(self, seq: Sequence) -> SequencePoses | None:
        """The poses if they need no computing (OXTS, the cache), else None; never starts a job."""
        if seq.id in self.known:
            return self.known[seq.id]
        poses = oxts_poses(seq) or cached_poses(self.cache_dir, seq)
        if poses is not None:
            self.known[seq.id] = poses
        return poses

    def failure(self, seq: Sequence) -> str | None:
        """Why the sequence's odometry failed, where it did on the data as it is now."""
        failed = self.errors.get(seq.id)
        return failed[1] if failed is not None and failed[0] == fingerprint(seq) else None

    def get(self, seq: Sequence) -> SequencePoses | tuple[int, int]:
        """The poses, or the running job's ``(done, total)``; RuntimeError where it failed on this data."""
        poses = self.ready(seq)
        if poses is not None:
            return poses
        with self.lock:
            if seq.id in self.errors:
                scans, why = self.errors[seq.id]
                if scans == fingerprint(seq):  # the same data fails the same way: not computed again
                    raise RuntimeError(why)
                del self.errors[seq.id]
            if seq.id in self.progress:
                return self.progress[seq.id]
            # Answered as started, read before the thread runs: a fast job may already have stepped
            # (or ended and dropped its entry) by the time this returns.
            started = self.progress[seq.id] = (0, len(seq.frames))
            threading.Thread(target=self._run, args=(seq,), name=f"poses-{seq.id}", daemon=True).start()
            return started

    def _run(self, seq: Sequence) -> None:
        def step(done: int, total: int) -> None:
            self.progress[seq.id] = (done, total)

        poses, failed = None, None
        try:
            poses = sequence_poses(seq, self.cache_dir, step)
        except Exception as exc:  # noqa: BLE001 - every request reports it until the data changes
            failed = (fingerprint(seq), f"odometry failed for {seq.id}: {exc}")
        with self.lock:  # the outcome and the job's end are seen together, never one without the other
            if poses is not None:
                self.known[seq.id] = poses
            if failed is not None:
                self.errors[seq.id] = failed
            self.progress.pop(seq.id, None)
