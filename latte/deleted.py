"""What the annotator deleted stays deleted: a recording's memory of its deleted boxes.

Each frame's saved annotation keeps the boxes deleted from it (``FrameAnnotation.deleted``, in
that frame's coordinates): a box there in the revision before and gone from the one saved is
remembered, as it was.  Undoing the deletion undoes the memory: a box back at its place (the same
box restored, or a new box drawn or clicked on that object) takes the memory away.

Proposals and tracking ask :func:`deleted_here` what was deleted at a frame, in that frame's
coordinates: its own deletions, and through the recording's poses those of its other frames (a
static thing, a wall or a sign post, stands at the same place of the world in every frame), and
leave out what lies there (:func:`at_deleted`).  Without poses only a frame's own deletions
count.  A thing that moves, at the place of a deleted box only while it passes, is proposed
again in the frames where it has left it.
"""

from __future__ import annotations

import threading
import weakref
from collections.abc import Iterable, Mapping

import numpy as np

from latte.annotation import BoxAnnotation
from latte.geometry import Box3D, bev_iou, bev_overlap
from latte.tracking.ego import transform_box

MAX_REMEMBERED = 500  # deletions a frame remembers (the oldest are forgotten first)
BACK_IOU = 0.3  # BEV IoU: a saved box this much on a deleted one is that object back
SAME_PLACE = 0.5  # a box covering this share of a deleted one's footprint (or the other way) lies there,
SIMILAR_AREA = 0.25  # where the smaller footprint is at least this share of the larger (a person before a
#                      deleted hedge is not the hedge)


def remember(before: Iterable[BoxAnnotation], remembered: Iterable[BoxAnnotation],
             boxes: Iterable[BoxAnnotation], also: Iterable[BoxAnnotation] = ()) -> tuple[BoxAnnotation, ...]:
    """The frame's memory after saving ``boxes`` over the revision that held ``before`` and
    remembered ``remembered``: the boxes gone from it added, those back at their place removed.
    ``also``: boxes the annotator deleted that no saved revision held (machine-made boxes offered
    and deleted before the frame was saved)."""
    boxes = list(boxes)
    kept = {b.id for b in boxes}
    known = {b.id for b in before}
    gone = [b for b in before if b.id not in kept] + [b for b in also if b.id not in known]
    memory = [m for m in [*remembered, *gone] if m.id not in kept
              and not any(bev_iou(m.box, b.box) >= BACK_IOU for b in boxes)]
    return tuple(memory[-MAX_REMEMBERED:])


def deleted_here(memory: Mapping[str, Iterable[BoxAnnotation]], frame_id: str,
                 poses: Mapping[str, np.ndarray] | None = None) -> list[BoxAnnotation]:
    """The boxes deleted at ``frame_id``, in its coordinates: ``memory`` holds each frame's
    deletions (frame id -> boxes); ``poses`` each frame's ``T_world_velo`` (4 x 4), without which,
    or for a frame without one, only ``frame_id``'s own deletions count."""
    out = list(memory.get(frame_id, ()))
    if poses is None or frame_id not in poses:
        return out
    to_here = np.linalg.inv(poses[frame_id])
    for other, boxes in memory.items():
        if other == frame_id or other not in poses:
            continue
        move = to_here @ poses[other]
        out += [BoxAnnotation(b.id, transform_box(b.box, move), b.label, track_id=b.track_id,
                              source=b.source) for b in boxes]
    return out


def at_deleted(box: Box3D, deleted: Iterable[BoxAnnotation]) -> BoxAnnotation | None:
    """The deleted box that ``box`` lies on (most of either's footprint covered, the two of a like
    size), or None."""
    area = box.size[0] * box.size[1]
    for d in deleted:
        other = d.box.size[0] * d.box.size[1]
        if bev_iou(box, d.box) >= BACK_IOU or (
                min(area, other) >= SIMILAR_AREA * max(area, other) and bev_overlap(box, d.box) >= SAME_PLACE):
            return d
    return None


_CACHES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # store -> {(sequence, frame): (revision, boxes)}
_LOCK = threading.Lock()


def recording_memory(store, sequence: str) -> dict[str, tuple[BoxAnnotation, ...]]:
    """Each saved frame's deletions in ``store`` (an :class:`latte.store.AnnotationStore`) for the
    recording ``sequence``: frame id -> boxes (frames that remember none left out).  A frame's file
    is read again only when its revision moved on."""
    with _LOCK:
        cache = _CACHES.setdefault(store, {})
    out = {}
    for frame, revision in store.revisions(sequence).items():
        hit = cache.get((sequence, frame))
        if hit is None or hit[0] != revision:
            saved = store.load(sequence, frame)
            hit = cache[(sequence, frame)] = (saved.revision, saved.deleted)
        if hit[1]:
            out[frame] = hit[1]
    return out
