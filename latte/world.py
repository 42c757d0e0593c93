"""The static world of a stretch of a drive: its scans put together in the world frame through the poses.

SemanticKITTI's point labeler labels a drive this way: the static world (road, buildings, poles) is
painted once on the scans of a stretch aggregated through the poses, and every scan takes the label of
where its points lie; moving things take theirs per scan.  Here:

* A point's place is its **fine voxel** (:data:`FINE`, 5 cm a side, in the world frame of the
  recording's poses with its first posed frame as the origin, :func:`anchored`), packed into one int64
  key (:func:`pack`).  The world's labels are kept per fine
  voxel (:mod:`latte.world_labels`), so a scan's point takes the label of the voxel it lies in: within a
  few centimetres of where it was painted.
* A scan's **static points** are those inside none of its saved boxes (a box's points take the box's
  label, per scan, moving or not) and within :data:`REACH` of the sensor (farther, a scan has too few
  returns a square metre to paint).
* The page is served one point a **display voxel** (``factor`` fine voxels a side: 2 for 10 cm, or by
  default the smallest from 2 up that keeps the stretch within :data:`MAX_POINTS`, about a scan's worth:
  what the page paints at 30 frames a second with software WebGL): the centroid of its points, their
  mean reflectance, ground where most of them are.  Painting a display point paints its fine voxels.
* **Stretches**: the drive is cut into runs of frames, a new one where the sensor has travelled
  :data:`STRETCH_METRES` since the run began or the run holds :data:`STRETCH_FRAMES` frames.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np

FINE = 0.05  # m: a fine voxel's side, the resolution the world's labels are kept at
REACH = 40.0  # m from the sensor: a scan's points farther away are not part of the world
STRETCH_METRES = 40.0
STRETCH_FRAMES = 60
MAX_POINTS = 150_000  # display points a stretch is served with at most, unless a finer voxel is asked for
FACTORS = (2, 3, 4, 6, 8, 12, 16)  # display voxels, in fine voxels a side
_BITS = 21
_OFFSET = 1 << (_BITS - 1)  # a fine voxel index is within +-2^20: +-52 km of the world's origin
_MASK = (1 << _BITS) - 1


class WorldError(ValueError):
    """A world that cannot be put together (no poses, coordinates beyond the keys' reach); the message says why."""


def voxel_indices(xyz: np.ndarray) -> np.ndarray:
    """(N, 3) int64 fine voxel indices of world points."""
    ijk = np.floor(np.asarray(xyz, dtype=np.float64) / FINE).astype(np.int64)
    if len(ijk) and (ijk.min() < -_OFFSET or ijk.max() >= _OFFSET):
        raise WorldError(f"points lie over {_OFFSET * FINE / 1000:.0f} km from the world's origin: beyond the "
                         "voxel keys")
    return ijk


def pack(ijk: np.ndarray) -> np.ndarray:
    """(N,) int64 keys of (N, 3) voxel indices (each within +-2^20)."""
    ijk = np.asarray(ijk, dtype=np.int64) + _OFFSET
    return (ijk[:, 0] << (2 * _BITS)) | (ijk[:, 1] << _BITS) | ijk[:, 2]


def unpack(keys: np.ndarray) -> np.ndarray:
    """(N, 3) voxel indices of packed keys."""
    keys = np.asarray(keys, dtype=np.int64)
    return np.stack([(keys >> (2 * _BITS)) & _MASK, (keys >> _BITS) & _MASK, keys & _MASK], axis=1) - _OFFSET


def fine_keys(points: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """The fine voxel key of each of a scan's (N, 3+) LiDAR-frame points, seen from ``pose`` (T_world_velo)."""
    xyz = np.asarray(points, dtype=np.float64)[:, :3]
    return pack(voxel_indices(xyz @ pose[:3, :3].T + pose[:3, 3]))


def anchored(poses: Mapping[str, np.ndarray], frame_ids: Iterable[str]) -> dict[str, np.ndarray]:
    """The poses with the first of ``frame_ids`` that has one as the world's origin (``T0^-1 T``): the
    voxel keys hold any drive near its start, whatever frame its poses come in (OXTS's lie thousands of
    kilometres from theirs; odometry's start at the first scan already)."""
    first = next((f for f in frame_ids if f in poses), None)
    if first is None:
        return {}
    to_origin = np.linalg.inv(np.asarray(poses[first], dtype=np.float64))
    return {fid: to_origin @ np.asarray(pose, dtype=np.float64) for fid, pose in poses.items()}


def stretches(frame_ids: Iterable[str], poses: Mapping[str, np.ndarray]) -> list[tuple[str, ...]]:
    """The drive's frames (those with a pose, in order) cut into stretches (see the module's note)."""
    out: list[list[str]] = []
    start = None
    for fid in frame_ids:
        if fid not in poses:
            continue
        here = np.asarray(poses[fid])[:3, 3]
        if not out or len(out[-1]) >= STRETCH_FRAMES or np.linalg.norm(here - start) > STRETCH_METRES:
            out.append([])
            start = here
        out[-1].append(fid)
    return [tuple(s) for s in out]


def stretch_of(frame_id: str, parts: list[tuple[str, ...]]) -> int:
    """The index of the stretch that holds ``frame_id``; WorldError where none does (it has no pose)."""
    for k, part in enumerate(parts):
        if frame_id in part:
            return k
    raise WorldError(f"frame {frame_id} has no pose: it is in no stretch of the drive's world")


@dataclass(frozen=True)
class Scan:
    """One scan of a stretch: ``points`` (N, 4) LiDAR frame, ``ground`` (N,) bool, its saved boxes and
    its ``pose`` (4, 4) T_world_velo."""

    frame_id: str
    points: np.ndarray
    ground: np.ndarray
    boxes: tuple
    pose: np.ndarray


def within_reach(points: np.ndarray) -> np.ndarray:
    """(N,) bool: those of a scan's (N, 3+) points within REACH of the sensor (across the ground)."""
    xyz = np.asarray(points, dtype=np.float64)[:, :3]
    return np.einsum("ij,ij->i", xyz[:, :2], xyz[:, :2]) <= REACH * REACH


def static_points(points: np.ndarray, boxes) -> np.ndarray:
    """(N,) bool: those of a scan's (N, 3+) points that are part of the world (inside none of its
    ``boxes``, within REACH of the sensor)."""
    from latte.point_labels import box_members

    xyz = np.asarray(points, dtype=np.float64)[:, :3]
    keep = within_reach(xyz)
    for members in box_members(xyz, boxes):
        keep[members] = False
    return keep


@dataclass(frozen=True, eq=False)
class WorldCloud:
    """A stretch's static world: ``points`` (M, 3) world-frame display points, their ``intensity`` (M,)
    and ``ground`` (M,) bool; ``keys`` (F,) the fine voxels it holds (sorted) and ``owner`` (F,) the
    display point each belongs to; ``factor``: a display voxel is that many fine voxels a side."""

    frames: tuple[str, ...]
    points: np.ndarray
    intensity: np.ndarray
    ground: np.ndarray
    keys: np.ndarray
    owner: np.ndarray
    factor: int
    token: str = field(default="")

    def __len__(self) -> int:
        return len(self.points)

    @property
    def voxel(self) -> float:
        """A display voxel's side, m."""
        return FINE * self.factor

    def in_frame(self, pose: np.ndarray) -> np.ndarray:
        """(M, 4) float32: the display points in the LiDAR frame of the scan at ``pose``, with their reflectance."""
        to_here = np.linalg.inv(np.asarray(pose, dtype=np.float64))
        xyz = self.points @ to_here[:3, :3].T + to_here[:3, 3]
        return np.column_stack([xyz, self.intensity]).astype(np.float32)

    def keys_of(self, indices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The fine voxels of the display points ``indices``: (keys, the position in ``indices`` of each)."""
        indices = np.asarray(indices, dtype=np.int64)
        where = np.full(len(self.points), -1, np.int64)
        where[indices] = np.arange(len(indices))
        pos = where[self.owner]
        held = pos >= 0
        return self.keys[held], pos[held]


def aggregate(scans: Iterable[Scan], factor: int | None = None) -> WorldCloud:
    """The static world of ``scans`` (a stretch), voxel-thinned for the page (see the module's note):
    ``factor`` fine voxels a display voxel's side (one of :data:`FACTORS`; None: the budget's)."""
    if factor is not None and factor not in FACTORS:
        raise WorldError(f"a display voxel is one of {', '.join(f'{f * FINE * 100:.0f} cm' for f in FACTORS)}")
    frames, places, ijk, intensity, ground = [], [], [], [], []
    for scan in scans:
        keep = static_points(scan.points, scan.boxes)
        xyz = np.asarray(scan.points, dtype=np.float64)[keep, :3]
        pose = np.asarray(scan.pose, dtype=np.float64)
        places.append(xyz @ pose[:3, :3].T + pose[:3, 3])
        ijk.append(voxel_indices(places[-1]))
        intensity.append(np.asarray(scan.points[keep, 3], dtype=np.float64))
        ground.append(np.asarray(scan.ground, dtype=bool)[keep])
        frames.append(scan.frame_id)
    if not frames:
        raise WorldError("a world needs at least one scan")
    ijk_all = np.concatenate(ijk)
    keys, fine_of = np.unique(pack(ijk_all), return_inverse=True)
    fine_ijk = unpack(keys)
    for side in (factor,) if factor else FACTORS:
        display, owner = np.unique(pack(fine_ijk // side), return_inverse=True)  # floor division
        if len(display) <= MAX_POINTS:
            break
    of_point = owner[fine_of]  # each aggregated point's display voxel
    count = np.bincount(of_point, minlength=len(display)).astype(np.float64)
    place = np.concatenate(places)
    points = np.column_stack([np.bincount(of_point, place[:, a], len(display)) for a in range(3)]) / count[:, None]
    mean_intensity = np.bincount(of_point, np.concatenate(intensity), len(display)) / count
    ground_share = np.bincount(of_point, np.concatenate(ground).astype(np.float64), len(display)) / count
    digest = hashlib.sha1(keys.tobytes())
    digest.update(owner.astype(np.int64).tobytes())
    return WorldCloud(tuple(frames), points, mean_intensity.astype(np.float32), ground_share >= 0.5, keys,
                      owner.astype(np.int64), side, digest.hexdigest()[:16])
