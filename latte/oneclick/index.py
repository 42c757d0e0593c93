"""A frame's points prepared for one-click: ground labels, KD-trees, built once per frame."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from latte.ground import GroundModel
from latte.oneclick.config import OneClickConfig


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
        # Position of each frame point in the object arrays (-1 for ground points).
        self.object_position = np.full(len(points), -1, dtype=np.int64)
        self.object_position[self.object_indices] = np.arange(len(self.object_indices))

    def tree_xyz(self, positions: np.ndarray) -> np.ndarray:
        """Return object points at ``positions`` in the clustering metric (z scaled)."""
        return self.object_xyz[positions] * np.array([1.0, 1.0, self.z_scale])

    def near(self, xyz: np.ndarray, radius: float) -> np.ndarray:
        """Return the object-array positions of the points within ``radius`` of (3,) ``xyz`` (z scaled)."""
        query = np.asarray(xyz, dtype=np.float64) * np.array([1.0, 1.0, self.z_scale])
        return np.asarray(self.object_tree.query_ball_point(query, radius), dtype=np.intp)
