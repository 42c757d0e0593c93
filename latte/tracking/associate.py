"""Which boxes already in a frame are the tracks carried into it: never a second box of one object.

A box there without a track id near a track's prediction is that track's box (Hungarian assignment
on centre distance).  A box of another track, not carried here, that lies on a prediction (a
one-click box made before tracking reached the frame) is the same object: an unverified one takes
the track's id and the track goes on through it; a verified one is the annotator's, kept to the
bit, and the track stops there.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from scipy.optimize import linear_sum_assignment

from latte.annotation import BoxAnnotation
from latte.geometry import Box3D, bev_iou


@dataclass
class Association:
    """The frame's boxes (with the track ids they took), the tracks that have a box there, what was said."""

    boxes: list[BoxAnnotation]
    taken: set[int]
    associated: int = 0  # boxes without a track id that took a track's
    merged: int = 0  # predictions that met a box of another track (the same object)
    notes: list[str] = field(default_factory=list)


def associate(existing: list[BoxAnnotation], predicted: dict[int, Box3D], carried: set[int],
              distance: float, duplicate_iou: float) -> Association:
    """Match the frame's ``existing`` boxes to the ``predicted`` boxes of the ``carried`` tracks:
    untracked ones within ``distance`` (m) of a prediction, other tracks' boxes overlapping one by
    ``duplicate_iou`` (BEV IoU) or more."""
    out = Association(boxes=list(existing), taken={b.track_id for b in existing if b.track_id is not None})
    free_tracks = [tid for tid in predicted if tid not in out.taken]
    free_boxes = [k for k, b in enumerate(existing) if b.track_id is None]
    if free_tracks and free_boxes:
        cost = np.array([[np.hypot(*(np.subtract(existing[k].box.center[:2], predicted[t].center[:2])))
                          for k in free_boxes] for t in free_tracks])
        for i, j in zip(*linear_sum_assignment(cost), strict=True):
            if cost[i, j] <= distance:
                k = free_boxes[j]
                out.boxes[k] = replace(existing[k], track_id=free_tracks[i])
                out.taken.add(free_tracks[i])
                out.associated += 1
    others = [k for k, b in enumerate(out.boxes) if b.track_id is not None and b.track_id not in carried]
    for tid in [t for t in predicted if t not in out.taken]:
        best, k = max(((bev_iou(out.boxes[k].box, predicted[tid]), k) for k in others), default=(0.0, -1))
        if best < duplicate_iou:
            continue
        mine = out.boxes[k]
        others.remove(k)
        out.taken.add(tid)
        out.merged += 1
        if mine.verified:
            out.notes.append(f"track {tid} met verified box {mine.id} (track {mine.track_id}) in this frame: "
                             "that box is kept as it is and the track stops here")
        else:
            out.boxes[k] = replace(mine, track_id=tid)
            out.notes.append(f"box {mine.id} is track {tid}'s object: it takes the track's id "
                             f"(was {mine.track_id}), no second box")
    return out
