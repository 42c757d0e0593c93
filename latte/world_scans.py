"""A recording's scans as its world sees them: the stretch that holds a frame, put together from the
scans and their saved boxes (:func:`stretch_world`), and what the painted world says of one scan
(:func:`world_of_scan`).  The poses are the recording's (:mod:`latte.tracking.poses`)."""

from __future__ import annotations

from latte.dataset import Sequence
from latte.store import AnnotationStore
from latte.world import Scan, WorldCloud, aggregate, anchored, stretch_of, stretches
from latte.world_labels import WorldLabels

_ANCHORED: dict[int, tuple[object, dict]] = {}  # id of a SequencePoses -> (it, its anchored poses)


def world_poses(seq: Sequence, poses) -> dict:
    """The recording's poses (a :class:`latte.tracking.poses.SequencePoses`) as its world uses them
    (:func:`latte.world.anchored`); one dict a poses object, so that what is kept per poses stays kept."""
    known = _ANCHORED.get(id(poses))
    if known is None or known[0] is not poses:
        known = (poses, anchored(poses.poses, seq.frame_ids))
        _ANCHORED[id(poses)] = known
    return known[1]


def stretch_frames(seq: Sequence, poses: dict, frame_id: str) -> tuple[int, tuple[str, ...]]:
    """The index of the stretch that holds ``frame_id`` and its frames (WorldError where it has no pose)."""
    parts = stretches(seq.frame_ids, poses)
    k = stretch_of(frame_id, parts)
    return k, parts[k]


def stretch_world(seq: Sequence, frames: tuple[str, ...], store: AnnotationStore, poses: dict, settings,
                  progress=None, factor: int | None = None) -> WorldCloud:
    """The static world of the stretch ``frames``: each scan read as the server reads it (``settings``,
    the recording's) with its saved boxes' points left out, ``factor`` fine voxels a display voxel
    (:func:`latte.world.aggregate`).  ``progress(done, total)`` after each scan."""
    from latte.exchange.common import read_scan

    def scans():
        for k, fid in enumerate(frames):
            frame = read_scan(seq.frame(fid), settings)
            yield Scan(fid, frame.points, frame.ground, store.load(seq.id, fid).boxes, poses[fid])
            if progress is not None:
                progress(k + 1, len(frames))

    return aggregate(scans(), factor)


def world_of_scan(labels: WorldLabels, points, poses: dict | None, frame_id: str):
    """What the painted world says of a scan's points, ``(semantic, instance, held)`` for
    :func:`latte.point_labels.first_pass` (which leaves the boxes' points out of it); None where nothing
    is painted or the frame has no pose."""
    if not len(labels) or not poses or frame_id not in poses:
        return None
    return labels.of_scan(points, poses[frame_id])


def painted_world(root, seq: Sequence, cache_dir=None) -> tuple[WorldLabels, dict | None]:
    """The recording's painted world labels under the annotations folder ``root`` and, where any are
    painted, its poses (OXTS, or the odometry cached under ``cache_dir``, ``<root>/.cache`` by default;
    computed there if missing: the same scans give the same poses)."""
    from pathlib import Path

    from latte.tracking.poses import sequence_poses
    from latte.world_labels import WorldLabelStore

    labels = WorldLabelStore(root).load(seq.id)
    if not len(labels) or not seq.is_sequence:
        return labels, None
    return labels, world_poses(seq, sequence_poses(seq, Path(cache_dir) if cache_dir else Path(root) / ".cache"))
