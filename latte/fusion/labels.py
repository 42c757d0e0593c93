"""A box's class from the camera: a vote over the instance classes of its in-view points."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np

from latte.geometry import Box3D
from latte.labels.classes import keyword_label
from latte.segmentation.base import Instance


@dataclass(frozen=True)
class LabelVote:
    label: str | None  # None when no in-view point of the box lies in a mask that maps to a class
    score: float  # share of the box's in-view points that voted for the label
    in_fov: bool  # whether any point of the box is in the camera's view
    votes: int


def vote_label(box: Box3D, points: np.ndarray, in_view: np.ndarray, ids: np.ndarray,
               instances: list[Instance]) -> LabelVote:
    """Vote the class of ``box`` from per-point instance ids (N,) of (N, 4) points."""
    inside = box.contains(points[:, :3]) & in_view
    n = int(np.count_nonzero(inside))
    if n == 0:
        return LabelVote(None, 0.0, False, 0)
    counts: Counter[str] = Counter()
    for k in ids[inside]:
        if k >= 0:
            label = keyword_label(instances[k].class_name)
            if label is not None:
                counts[label] += 1
    if not counts:
        return LabelVote(None, 0.0, True, n)
    label, votes = counts.most_common(1)[0]
    return LabelVote(label, votes / n, True, n)
