"""A box's class from the camera: a vote over the instance classes of its in-view points."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np

from latte.geometry import Box3D
from latte.labels.classes import keyword_label
from latte.segmentation.base import Instance

MIN_SHARE_BEHIND = 0.5  # masks seen "through" decide only when they hold this share of the box's points


@dataclass(frozen=True)
class LabelVote:
    label: str | None  # None when no in-view point of the box lies in a mask that maps to a class
    score: float  # share of the box's in-view points that voted for the label
    in_fov: bool  # whether any point of the box is in the camera's view
    votes: int  # the box's in-view points
    behind: bool = False  # decided by mask pixels whose points depth clustering gave to a nearer object


def _count(names) -> Counter[str]:
    counts: Counter[str] = Counter()
    for name in names:
        label = keyword_label(name)
        if label is not None:
            counts[label] += 1
    return counts


def vote_label(box: Box3D, points: np.ndarray, in_view: np.ndarray, ids: np.ndarray,
               instances: list[Instance], pixels: tuple[np.ndarray, np.ndarray] | None = None) -> LabelVote:
    """Vote the class of ``box`` from per-point instance ids (N,) of (N, 4) points.

    The points an instance kept (its depth cluster) vote first.  When none of the box's
    points was kept by any instance but most of them lie inside one mask anyway, the
    mask is read as seeing this object behind what took its pixels' points (a rectangle
    or a loose mask around an occluded object): given the points' pixel ``(cols, rows)``
    (N,), those points vote, and the answer says so (``behind``).
    """
    inside = box.contains(points[:, :3]) & in_view
    n = int(np.count_nonzero(inside))
    if n == 0:
        return LabelVote(None, 0.0, False, 0)
    counts = _count(instances[k].class_name for k in ids[inside] if k >= 0)
    behind = False
    if not counts and pixels is not None and not (ids[inside] >= 0).any():
        cols, rows = pixels[0][inside], pixels[1][inside]
        for inst in instances:  # each class counts the box's points inside its best mask
            label = keyword_label(inst.class_name)
            seen = int(np.count_nonzero(inst.mask[rows, cols]))
            if label is not None and seen >= MIN_SHARE_BEHIND * n:
                counts[label] = max(counts[label], seen)
        behind = bool(counts)
    if not counts:
        return LabelVote(None, 0.0, True, n)
    label, votes = counts.most_common(1)[0]
    return LabelVote(label, votes / n, True, n, behind)
