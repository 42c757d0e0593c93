"""One frame's camera fusion, computed once: its points projected and given their instances."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from latte.calibration import Calibration
from latte.fusion.labels import LabelVote, vote_label
from latte.fusion.projection import FusionConfig, instances_of_projected, project_points
from latte.geometry import Box3D
from latte.segmentation.base import Instance


@dataclass(frozen=True, eq=False)
class FrameFusion:
    """Points (N, 4) seen by the camera: pixel ``cols``/``rows`` (N,), ``in_view`` (N,) bool and the
    instance index of each point ``ids`` (N,) int32 (-1 none), from ``source`` ("masks" or "maskrcnn")."""

    image: np.ndarray
    calib: Calibration
    instances: list[Instance]
    source: str
    cols: np.ndarray
    rows: np.ndarray
    in_view: np.ndarray
    ids: np.ndarray

    @classmethod
    def compute(cls, points: np.ndarray, ground: np.ndarray | None, image: np.ndarray, calib: Calibration,
                instances: list[Instance], source: str, config: FusionConfig | None = None) -> FrameFusion:
        size = (image.shape[1], image.shape[0])
        projection = project_points(points, calib, size)
        ids = instances_of_projected(projection, instances, config or FusionConfig(), ground)
        cols, rows, _, in_view = projection
        return cls(image, calib, instances, source, cols, rows, in_view, ids)

    def vote(self, box: Box3D, points: np.ndarray) -> LabelVote:
        return vote_label(box, points, self.in_view, self.ids, self.instances, (self.cols, self.rows))
