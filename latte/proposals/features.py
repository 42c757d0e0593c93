"""What a proposed box looks like, as numbers a classifier can learn the annotator's verdict from.

The rules score a proposal by its size against the class prior, its solidity and the free space
around it; what they cannot know is what this project's false boxes look like (its shop
windows, fences and cranes).  The features here describe any proposed box on its frame's index,
whichever part of the tool proposed it, from the points alone: where it is (range, height of
its bottom above the ground plane), how big it is against its class's prior, how many points it
holds for its range (counted as the reference sensor would see them: a 32-beam sensor's are
fewer) and how they fill it (the share of its footprint's cells holding points, how high they
reach, how spread over its height they are), what crowds it (the points in a band around it,
per point of its own) and the rules' own verdict (score, class, source).
"""

from __future__ import annotations

import math

import numpy as np

from latte.geometry import Box3D
from latte.labels.classes import CLASSES
from latte.oneclick.index import FrameIndex

BAND = 1.0  # m: the band around a box whose points crowd it
CELL = 0.25  # m: the footprint's cells for its fill

NAMES = ("rule_score", "from_masks", "range", "bottom_above_ground", "log_length_ratio", "log_width_ratio",
         "log_height_ratio", "length", "width", "height", "log_points", "log_points_at_range", "fill",
         "top_share", "z_spread", "crowd", *(f"class_{c}" for c in CLASSES))


def proposal_features(index: FrameIndex, box: Box3D, label: str, score: float, source: str) -> np.ndarray:
    """The (len(NAMES),) float64 features of a proposed ``box`` of class ``label`` on its frame's ``index``."""
    prior = index.config.size_priors.get(label) or box.size
    near = index.in_box(box, BAND)
    local = box.to_local(index.object_xyz[near])
    half = np.asarray(box.size, dtype=np.float64) / 2
    inside = np.all(np.abs(local) <= half, axis=1)
    local = local[inside]
    n = len(local)
    around = len(near) - n
    r = float(math.hypot(box.center[0], box.center[1]))
    ground = float(index.ground_model.ground_z(np.asarray([box.center[:2]]))[0])  # the plane: cheap, and enough
    if n:
        shape = np.maximum(np.ceil(2 * half[:2] / CELL).astype(np.int64), 1)
        cell = np.minimum(((local[:, :2] + half[:2]) / CELL).astype(np.int64), shape - 1)
        fill = np.count_nonzero(np.bincount(cell[:, 0] * shape[1] + cell[:, 1], minlength=int(shape.prod()))) \
            / float(shape.prod())
        rise = local[:, 2] + half[2] + (box.bottom_z - ground)  # above the ground
        top_share = np.count_nonzero(rise >= 0.5 * box.size[2]) / n
        mean = float(rise.sum()) / n
        z_spread = math.sqrt(max(float(rise @ rise) / n - mean * mean, 0.0)) / max(box.size[2], 0.1)
    else:
        fill = top_share = z_spread = 0.0
    classes = [1.0 if label == c else 0.0 for c in CLASSES]
    seen = n / index.sensor.raw_density  # as many as the reference sensor (an HDL-64E) puts there
    return np.array([
        score, 1.0 if source == "masks" else 0.0, r, box.bottom_z - ground,
        *(math.log(max(s, 0.05) / max(p, 0.05)) for s, p in zip(box.size, prior, strict=True)),
        *box.size, math.log1p(seen), math.log1p(seen * (r / 10.0) ** 2), fill, top_share, z_spread,
        around / max(n, 1), *classes,
    ], dtype=np.float64)
