"""A frame's points prepared for one-click: ground labels, KD-trees, built once per frame."""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np
from scipy.spatial import cKDTree

from latte.geometry import Box3D
from latte.ground import GroundModel
from latte.oneclick.boxquery import SortedPoints, ray_counts
from latte.oneclick.config import OneClickConfig, for_sensor
from latte.oneclick.growth import CellGrid
from latte.sensor import SensorModel, measure_sensor


@dataclass(frozen=True)
class Voxels:
    """Points (M, 3) pooled by cell: each cell's centroid, point ``count``, horizontal ``range``,
    the ``grid`` its ball queries and growth run on, and the cell ``of`` each point (M,).  Cluster
    growth walks cells, not points: a wall or a near truck holds ten thousand points in a few
    thousand cells."""

    centroid: np.ndarray
    count: np.ndarray
    range: np.ndarray
    grid: CellGrid
    of: np.ndarray

    @classmethod
    def build(cls, xyz: np.ndarray, size: float) -> Voxels:
        if len(xyz) == 0:
            return cls(np.zeros((0, 3)), np.zeros(0, np.int64), np.zeros(0), CellGrid.build(np.zeros((0, 3))),
                       np.zeros(0, np.int64))
        cells = np.floor(xyz / size).astype(np.int64)
        cells -= cells.min(axis=0)
        dims = cells.max(axis=0) + 1
        key = (cells[:, 0] * dims[1] + cells[:, 1]) * dims[2] + cells[:, 2]
        _, of, count = np.unique(key, return_inverse=True, return_counts=True)
        centroid = np.column_stack([np.bincount(of, weights=xyz[:, k]) for k in range(3)]) / count[:, None]
        return cls(centroid, count, np.hypot(centroid[:, 0], centroid[:, 1]), CellGrid.build(centroid), of.ravel())


def neighbourhood_radius(vox: Voxels, config: OneClickConfig) -> np.ndarray:
    """Each voxel's DBSCAN radius: ``eps`` near the sensor, ``eps_per_metre`` of its range farther out
    (the beams spread).  A cell stands at its points' centroid, up to half a cell from any of them:
    the radius allows for it."""
    return np.maximum(config.eps, config.eps_per_metre * vox.range) + config.voxel / 4


class FrameIndex:
    """A frame's points with its ground labels and spatial indices, built once per frame.

    ``points`` (N, 4) float32 LiDAR frame; ``ground`` (N,) bool; ``ground_model`` the planes.
    """

    def __init__(
        self, points: np.ndarray, ground: np.ndarray, ground_model: GroundModel, config: OneClickConfig | None = None,
        sensor: SensorModel | None = None,
    ):
        self.points = points
        self.ground = ground
        self.ground_model = ground_model
        self.all_tree = cKDTree(points[:, :3])
        # The sensor as its scan shows it (a part of a frame is no scan: its index is given the frame's)
        self.sensor = sensor if sensor is not None else measure_sensor(points, self.all_tree)
        # The one config of every click on this index, set for its sensor
        self.config = for_sensor(config or OneClickConfig(), self.sensor)
        z_scale = self.config.z_scale
        self.object_indices = np.flatnonzero(~ground)
        self.object_xyz = np.asarray(points[self.object_indices, :3], dtype=np.float64)
        self.z_scale = z_scale
        self.object_tree = cKDTree(self.object_xyz * np.array([1.0, 1.0, z_scale]))
        self.object_range = np.hypot(self.object_xyz[:, 0], self.object_xyz[:, 1])
        # The highest beam's elevation (rad): a top seen there may be cut by the field of view.
        self.top_elevation = self.sensor.top_elevation
        # Position of each frame point in the object arrays (-1 for ground points).
        self.object_position = np.full(len(points), -1, dtype=np.int64)
        self.object_position[self.object_indices] = np.arange(len(self.object_indices))

    def use_priors(self, priors: dict[str, tuple[float, float, float]]) -> FrameIndex:
        """Make ``priors`` the classes' size priors of what is fitted on this index from now on (a
        project's learned priors move as its annotator works: :mod:`latte.learning`); the index."""
        if self.config.size_priors != priors:
            self.config = replace(self.config, size_priors=dict(priors))
        return self

    @cached_property
    def _ground_tree(self) -> tuple[cKDTree, np.ndarray]:
        ground = np.asarray(self.points[self.ground, :3], dtype=np.float64)
        return cKDTree(ground[:, :2]), ground[:, 2]

    def ground_under(self, xy: np.ndarray) -> float:
        """The ground's height (m) under a (2,) position: the median of the frame's ground points within
        ``config.ground_radius`` of it (a tenth of its range, 1 m at least: near the sensor the road is
        dense) where there are ``config.ground_min_points`` of them, else the ground plane's.  The road
        under an object, not a plane fitted over a quarter of a range ring."""
        xy = np.asarray(xy, dtype=np.float64).reshape(2)
        tree, z = self._ground_tree
        radius = min(self.config.ground_radius, max(1.0, 0.1 * float(np.hypot(xy[0], xy[1]))))
        near = tree.query_ball_point(xy, radius, return_sorted=False) if tree.n else []
        if len(near) >= self.config.ground_min_points:
            return float(np.median(z[near]))
        return float(self.ground_model.ground_z(xy[None])[0])

    @cached_property
    def voxels(self) -> Voxels:
        """The object points pooled in ``config.voxel`` cells of the clustering metric, for cluster growth."""
        return Voxels.build(self.object_xyz * np.array([1.0, 1.0, self.z_scale]), self.config.voxel)

    @cached_property
    def voxel_radius(self) -> np.ndarray:
        """Each voxel's neighbourhood radius for cluster growth under the index's config."""
        return neighbourhood_radius(self.voxels, self.config)

    @cached_property
    def _sorted(self) -> SortedPoints:
        return SortedPoints(self.object_xyz)

    def in_box(self, box: Box3D, margin: float = 0.0) -> np.ndarray:
        """The object-array positions (ascending) of the non-ground points in ``box`` grown by
        ``margin`` m on every side."""
        return self._sorted.in_box(box, margin)

    def tree_xyz(self, positions: np.ndarray) -> np.ndarray:
        """Return object points at ``positions`` in the clustering metric (z scaled)."""
        return self.object_xyz[positions] * np.array([1.0, 1.0, self.z_scale])

    @cached_property
    def _by_azimuth(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every frame point (ground too) sorted by azimuth: ``(azimuths (N,), elevations (N,), xyz (N, 3))``."""
        xyz = np.asarray(self.points[:, :3], dtype=np.float64)
        azimuth = np.arctan2(xyz[:, 1], xyz[:, 0])
        order = np.argsort(azimuth)
        xyz = xyz[order]
        return azimuth[order], np.arctan2(xyz[:, 2], np.hypot(xyz[:, 0], xyz[:, 1])), xyz

    def _azimuth_spans(self, a: float, b: float) -> list[tuple[int, int]]:
        """The ranges ``(i, j)`` of :attr:`_by_azimuth`'s order seen at azimuths ``a`` to ``b`` (rad,
        ``a <= b``, at most one turn past +-pi): two where the span wraps past +-pi."""
        azimuth = self._by_azimuth[0]
        spans = [(a, b)]
        if a < -np.pi:  # the span wraps past +-pi (boxquery._ray_counts splits its spans so too)
            spans = [(-np.pi, b), (a + 2 * np.pi, np.pi)]
        elif b > np.pi:
            spans = [(a, np.pi), (-np.pi, b - 2 * np.pi)]
        return [tuple(int(k) for k in np.searchsorted(azimuth, span)) for span in spans]

    def in_directions(self, a: float, b: float, up_lo: float, up_hi: float) -> np.ndarray:
        """The frame's points (M, 3), ground too, seen at azimuths ``a`` to ``b`` (rad, ``a <= b``, at
        most one turn past +-pi) and elevations ``up_lo`` to ``up_hi``."""
        _, elevation, xyz = self._by_azimuth
        parts = []
        for i, j in self._azimuth_spans(a, b):
            up = elevation[i:j]
            parts.append(xyz[i:j][(up >= up_lo) & (up <= up_hi)])
        return parts[0] if len(parts) == 1 else np.concatenate(parts)

    def rays_at(self, axes: np.ndarray, lo: np.ndarray, hi: np.ndarray, z_lo: float, z_hi: float,
                margin: float, most: int = 400) -> tuple[int, int, int]:
        """What the sensor (the origin) saw of a region, the box ``lo <= xy @ axes.T <= hi``,
        ``z_lo <= z <= z_hi``: ``(through, hidden, stopped)``, how many of the frame's rays (ground
        points too) crossed it and ended at least ``margin`` m past it (a solid object there would
        have stopped them), how many would have reached it but ended at least ``margin`` m short of
        it (something nearer hides it), and how many ended in it or within ``margin`` of it.  Of
        more than ``most`` rays in its directions an evenly strided sample that big is counted."""
        azimuth, elevation, xyz = self._by_azimuth
        return ray_counts(azimuth, elevation, xyz, axes, lo, hi, z_lo, z_hi, margin, most)

    def near(self, xyz: np.ndarray, radius: float) -> np.ndarray:
        """Return the object-array positions of the points within ``radius`` of (3,) ``xyz`` (z scaled)."""
        query = np.asarray(xyz, dtype=np.float64) * np.array([1.0, 1.0, self.z_scale])
        return np.asarray(self.object_tree.query_ball_point(query, radius), dtype=np.intp)
