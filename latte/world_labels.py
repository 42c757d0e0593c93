"""The labels painted on a recording's static world, kept per fine voxel of the world frame.

One set a recording (its stretches share it: the road painted from one stretch is labelled in the
scans of the next that see it), saved in revisions under the annotations folder::

    <sequence id>/world/<r>.npz   revision r: keys (int64, sorted), semantic and instance (uint16)

A save names the revision it edits (0: none yet) and fails with :class:`~latte.store.ConflictError`
when another was saved in between; every revision is kept, written atomically (a crash leaves the one
before).  A scan's points take the label of the fine voxel they lie in (:meth:`WorldLabels.of_scan`);
the page paints display points, each of which stands for its fine voxels (:meth:`WorldLabels.painted_on`).
"""

from __future__ import annotations

import io
import re
import threading
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from latte.atomic import atomic_write
from latte.point_labels import MAX_ID, PointLabelError
from latte.store import ConflictError, CorruptAnnotationError, UnknownRevisionError, _check_id
from latte.world import WorldCloud, fine_keys, within_reach

_REVISION = re.compile(r"^([1-9][0-9]*)\.npz$")


@dataclass(frozen=True, eq=False)
class WorldLabels:
    """Painted fine voxels: ``keys`` (K,) int64 sorted and unique, each one's ``semantic`` and ``instance``
    id (K,) uint16; ``revision`` the saved revision they are (0: nothing saved)."""

    keys: np.ndarray
    semantic: np.ndarray
    instance: np.ndarray
    revision: int = 0
    poses: dict | None = None  # frame id -> the (4, 4) world pose it was painted with (None: not known)

    def __post_init__(self):
        keys = np.asarray(self.keys, dtype=np.int64).ravel()
        sem = np.asarray(self.semantic).ravel()
        ins = np.asarray(self.instance).ravel()
        if not (len(keys) == len(sem) == len(ins)):
            raise PointLabelError(f"world labels: {len(keys)} voxels, {len(sem)} semantic and {len(ins)} instance ids")
        if len(keys) and np.any(np.diff(keys) <= 0):
            raise PointLabelError("world labels: the voxel keys must be sorted and unique")
        for name, values in (("semantic", sem), ("instance", ins)):
            if len(values) and (values.min() < 0 or values.max() > MAX_ID):
                raise PointLabelError(f"world labels: {name} ids must be 0..{MAX_ID}")
        for name, values in (("keys", keys), ("semantic", sem.astype(np.uint16)), ("instance", ins.astype(np.uint16))):
            values.setflags(write=False)
            object.__setattr__(self, name, values)

    @classmethod
    def empty(cls) -> WorldLabels:
        return cls(np.zeros(0, np.int64), np.zeros(0, np.uint16), np.zeros(0, np.uint16))

    def __len__(self) -> int:
        return len(self.keys)

    def lookup(self, keys: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(semantic, instance, held) of each of ``keys``: held where that voxel is painted."""
        keys = np.asarray(keys, dtype=np.int64)
        if not len(self.keys):
            zeros = np.zeros(len(keys), np.uint16)
            return zeros, zeros.copy(), np.zeros(len(keys), bool)
        at = np.minimum(np.searchsorted(self.keys, keys), len(self.keys) - 1)
        held = self.keys[at] == keys
        return (np.where(held, self.semantic[at], 0).astype(np.uint16),
                np.where(held, self.instance[at], 0).astype(np.uint16), held)

    def of_scan(self, points: np.ndarray, pose: np.ndarray):
        """What the world says of a scan's (N, 3+) points at ``pose``: (semantic, instance, held), held only
        within the world's reach (:func:`latte.world.within_reach`; the points of the scan's boxes are the
        boxes', which :func:`latte.point_labels.first_pass` leaves out of the world's)."""
        semantic, instance, held = self.lookup(fine_keys(points, pose))
        held &= within_reach(points)
        return semantic, instance, held

    def of_cloud(self, cloud: WorldCloud) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(semantic, instance, held) of each display point: the label most of its painted fine voxels carry."""
        semantic, instance, held = self.lookup(cloud.keys)
        out_sem = np.zeros(len(cloud), np.uint16)
        out_ins = np.zeros(len(cloud), np.uint16)
        owner = cloud.owner[held]
        if len(owner):
            pair = (owner << 32) | (semantic[held].astype(np.int64) << 16) | instance[held].astype(np.int64)
            pairs, counts = np.unique(pair, return_counts=True)
            order = np.lexsort((counts, pairs >> 32))  # by display point, the most voxels last
            best = pairs[order][np.r_[np.diff(pairs[order] >> 32) != 0, True]]
            at = best >> 32
            out_sem[at] = (best >> 16) & MAX_ID
            out_ins[at] = best & MAX_ID
        painted = np.zeros(len(cloud), bool)
        painted[owner] = True
        return out_sem, out_ins, painted

    def painted_on(self, cloud: WorldCloud, indices, semantic, instance) -> WorldLabels:
        """These labels with the display points of ``cloud`` painted as ``indices`` say: the whole set of
        the cloud's painted points, as :meth:`of_cloud` gave them and the page changed them.  A point named
        with the label it was given keeps its voxels as they are (painted finer, or partly: that stays);
        one whose label changed, or newly painted, gives it to all of its voxels; a painted point not
        named is no longer painted.  The voxels of other stretches are kept."""
        indices = np.asarray(indices, dtype=np.int64)
        semantic, instance = np.asarray(semantic), np.asarray(instance)
        if not (len(indices) == len(semantic) == len(instance)):
            raise PointLabelError(f"world labels: {len(indices)} points, {len(semantic)} semantic and "
                                  f"{len(instance)} instance ids: one of each a point")
        if len(indices) and (indices.min() < 0 or indices.max() >= len(cloud)):
            raise PointLabelError(f"world labels name point {int(indices.max())}, but the stretch has {len(cloud)}")
        was_sem, was_ins, was_held = self.of_cloud(cloud)
        same = was_held[indices] & (was_sem[indices] == semantic) & (was_ins[indices] == instance)
        kept_points = np.zeros(len(cloud), bool)
        kept_points[indices[same]] = True
        # Voxels elsewhere, and those of the points named as they were, keep their labels.
        keep = ~np.isin(self.keys, cloud.keys, assume_unique=True)
        inside = ~keep
        at = np.searchsorted(cloud.keys, self.keys[inside])
        keep[np.flatnonzero(inside)] = kept_points[cloud.owner[at]]
        changed = ~same
        keys, pos = cloud.keys_of(indices[changed])
        all_keys = np.concatenate([self.keys[keep], keys])
        order = np.argsort(all_keys, kind="stable")
        return WorldLabels(all_keys[order], np.concatenate([self.semantic[keep], semantic[changed][pos]])[order],
                           np.concatenate([self.instance[keep], instance[changed][pos]])[order])


class WorldLabelStore:
    """Each recording's world labels under the annotations folder ``root``; safe across threads of one process."""

    def __init__(self, root: Path | str):
        self.root = Path(root)
        self._lock = threading.Lock()
        self._loaded: dict[str, WorldLabels] = {}  # sequence -> the revision read last (files never change)

    def _folder(self, sequence: str) -> Path:
        return self.root / _check_id(sequence, "sequence") / "world"

    def revisions(self, sequence: str) -> list[int]:
        """The saved revisions, oldest first."""
        folder = self._folder(sequence)
        if not folder.is_dir():
            return []
        return sorted(int(m.group(1)) for p in folder.iterdir() if (m := _REVISION.match(p.name)))

    def load(self, sequence: str, revision: int | None = None) -> WorldLabels:
        """The world labels at ``revision`` (the latest by default; none saved: empty, revision 0)."""
        known = self.revisions(sequence)
        if revision is None:
            revision = known[-1] if known else 0
        if revision == 0:
            return WorldLabels.empty()
        if revision not in known:
            raise UnknownRevisionError(f"{sequence}'s world labels have no revision {revision}")
        last = self._loaded.get(sequence)
        if last is not None and last.revision == revision:
            return last
        path = self._folder(sequence) / f"{revision}.npz"
        try:
            with np.load(path, allow_pickle=False) as data:
                poses = None
                if "pose_frames" in data:
                    poses = dict(zip(data["pose_frames"].tolist(), data["pose_values"], strict=True))
                labels = WorldLabels(data["keys"], data["semantic"], data["instance"], revision, poses)
            self._loaded[sequence] = labels
            return labels
        except (OSError, KeyError, ValueError) as exc:
            raise CorruptAnnotationError(f"world labels file {path} cannot be read: {exc}") from None

    def save(self, sequence: str, revision: int, labels: WorldLabels, poses: dict | None = None) -> WorldLabels:
        """Save ``labels`` as the revision after ``revision``, which must be the latest (else ConflictError),
        with the world ``poses`` (frame id -> 4 x 4) they were painted in."""
        with self._lock:
            known = self.revisions(sequence)
            current = known[-1] if known else 0
            if revision != current:
                raise ConflictError(sequence, "world", revision, current)
            buffer = io.BytesIO()
            frames = sorted(poses or {})
            np.savez_compressed(buffer, keys=labels.keys.astype("<i8"), semantic=labels.semantic.astype("<u2"),
                                instance=labels.instance.astype("<u2"), pose_frames=np.array(frames, dtype=str),
                                pose_values=np.array([poses[f] for f in frames], dtype="<f8").reshape(-1, 4, 4))
            folder = self._folder(sequence)
            folder.mkdir(parents=True, exist_ok=True)
            atomic_write(folder / f"{current + 1}.npz", buffer.getvalue())
            return WorldLabels(labels.keys, labels.semantic, labels.instance, current + 1, poses)


def pose_shift(painted_with: dict | None, poses: dict) -> float | None:
    """How far (m) a point within the world's reach of a sensor moves between the poses the labels were
    painted with and ``poses`` (the most over the frames both have); None where that is not known."""
    from latte.world import REACH

    common = sorted(set(painted_with or {}) & set(poses))
    if not common:
        return None
    worst = 0.0
    for fid in common:
        a, b = np.asarray(painted_with[fid]), np.asarray(poses[fid])
        turn = np.arccos(np.clip((np.trace(a[:3, :3].T @ b[:3, :3]) - 1) / 2, -1.0, 1.0))
        worst = max(worst, float(np.linalg.norm(a[:3, 3] - b[:3, 3]) + REACH * turn))
    return worst
