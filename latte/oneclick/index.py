"""A frame's points prepared for one-click: ground labels, KD-trees, built once per frame."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.spatial import cKDTree

from latte.ground import GroundModel
from latte.oneclick.config import OneClickConfig


@dataclass(frozen=True)
class Voxels:
    """Points (M, 3) pooled by cell: each cell's centroid, point ``count``, horizontal ``range``,
    its KD-tree, and the cell ``of`` each point (M,).  Cluster growth walks cells, not points:
    a wall or a near truck holds ten thousand points in a few thousand cells."""

    centroid: np.ndarray
    count: np.ndarray
    range: np.ndarray
    tree: cKDTree
    of: np.ndarray

    @classmethod
    def build(cls, xyz: np.ndarray, size: float) -> Voxels:
        if len(xyz) == 0:
            return cls(np.zeros((0, 3)), np.zeros(0, np.int64), np.zeros(0), cKDTree(np.zeros((0, 3))),
                       np.zeros(0, np.int64))
        cells = np.floor(xyz / size).astype(np.int64)
        cells -= cells.min(axis=0)
        dims = cells.max(axis=0) + 1
        key = (cells[:, 0] * dims[1] + cells[:, 1]) * dims[2] + cells[:, 2]
        _, of, count = np.unique(key, return_inverse=True, return_counts=True)
        centroid = np.column_stack([np.bincount(of, weights=xyz[:, k]) for k in range(3)]) / count[:, None]
        return cls(centroid, count, np.hypot(centroid[:, 0], centroid[:, 1]), cKDTree(centroid), of.ravel())


class FrameIndex:
    """A frame's points with its ground labels and spatial indices, built once per frame.

    ``points`` (N, 4) float32 LiDAR frame; ``ground`` (N,) bool; ``ground_model`` the planes.
    """

    def __init__(
        self, points: np.ndarray, ground: np.ndarray, ground_model: GroundModel, config: OneClickConfig | None = None
    ):
        self.config = config or OneClickConfig()  # the one config of every click on this index
        z_scale = self.config.z_scale
        self.points = points
        self.ground = ground
        self.ground_model = ground_model
        self.all_tree = cKDTree(points[:, :3])
        self.object_indices = np.flatnonzero(~ground)
        self.object_xyz = np.asarray(points[self.object_indices, :3], dtype=np.float64)
        self.z_scale = z_scale
        self.object_tree = cKDTree(self.object_xyz * np.array([1.0, 1.0, z_scale]))
        self.object_range = np.hypot(self.object_xyz[:, 0], self.object_xyz[:, 1])
        # The highest beam's elevation (rad): a top seen there may be cut by the field of view.
        far = np.hypot(points[:, 0], points[:, 1]) > 2.0
        self.top_elevation = float(np.percentile(np.arctan2(points[far, 2], np.hypot(points[far, 0], points[far, 1])),
                                                 99.9)) if far.any() else None
        # Position of each frame point in the object arrays (-1 for ground points).
        self.object_position = np.full(len(points), -1, dtype=np.int64)
        self.object_position[self.object_indices] = np.arange(len(self.object_indices))

    @cached_property
    def voxels(self) -> Voxels:
        """The object points pooled in ``config.voxel`` cells of the clustering metric, for cluster growth."""
        return Voxels.build(self.object_xyz * np.array([1.0, 1.0, self.z_scale]), self.config.voxel)

    @cached_property
    def voxel_radius(self) -> np.ndarray:
        """Each voxel's neighbourhood radius for cluster growth under the index's config."""
        from latte.oneclick.cluster import _radius

        return _radius(self.voxels, self.config)

    def tree_xyz(self, positions: np.ndarray) -> np.ndarray:
        """Return object points at ``positions`` in the clustering metric (z scaled)."""
        return self.object_xyz[positions] * np.array([1.0, 1.0, self.z_scale])

    def near(self, xyz: np.ndarray, radius: float) -> np.ndarray:
        """Return the object-array positions of the points within ``radius`` of (3,) ``xyz`` (z scaled)."""
        query = np.asarray(xyz, dtype=np.float64) * np.array([1.0, 1.0, self.z_scale])
        return np.asarray(self.object_tree.query_ball_point(query, radius), dtype=np.intp)
