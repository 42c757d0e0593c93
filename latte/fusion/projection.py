"""Project LiDAR points into the camera and give each the instance whose mask it falls in.

Ground points never belong to an instance.  Mask edges bleed background points
into an instance (a point seen just past a car's outline lands inside its mask).  So an instance keeps one depth
cluster: its points' camera depths are sorted and split wherever two neighbours
are more than ``gap + gap_share * depth`` apart, and the nearest cluster holding a
fair share of the points is the object (it stands in front of what the mask's
edges let through); the rest are background seen through the mask.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from latte.calibration import NEAR_PLANE, Calibration
from latte.segmentation.base import Instance


@dataclass(frozen=True)
class FusionConfig:
    depth_gap: float = 1.0  # m...
    depth_gap_share: float = 0.05  # ...plus this share of the depth separate two depth clusters
    min_cluster_share: float = 0.2  # the nearest cluster with this share of a mask's points is its object
    min_cluster_points: int = 3


def project_points(points: np.ndarray, calib: Calibration, image_size: tuple[int, int]):
    """Return pixel columns/rows (N,) int, camera depth (N,) and the in-view mask (N,) of LiDAR points.

    One 3 x 4 matrix ``P2 @ T_rect_velo`` on contiguous float32 columns: the same
    projection as ``Calibration.project_velo``, several times faster for a whole scan.
    """
    M = (calib.P2 @ calib.T_rect_velo).astype(np.float32)
    R = calib.T_rect_velo.astype(np.float32)
    x, y, z = np.ascontiguousarray(points[:, :3].T, dtype=np.float32)
    w = M[2, 0] * x + M[2, 1] * y + M[2, 2] * z + M[2, 3]
    depth = R[2, 0] * x + R[2, 1] * y + R[2, 2] * z + R[2, 3]  # along the rectified optical axis
    width, height = image_size
    with np.errstate(divide="ignore", invalid="ignore"):
        u = (M[0, 0] * x + M[0, 1] * y + M[0, 2] * z + M[0, 3]) / w
        v = (M[1, 0] * x + M[1, 1] * y + M[1, 2] * z + M[1, 3]) / w
        in_view = (depth >= NEAR_PLANE) & (u >= 0) & (u < width) & (v >= 0) & (v < height)
    cols = np.where(in_view, u, 0).astype(np.int64)
    rows = np.where(in_view, v, 0).astype(np.int64)
    return cols, rows, depth, in_view


def dominant_depth(depths: np.ndarray, config: FusionConfig) -> np.ndarray:
    """Return the (K,) bool mask of the object's depth cluster among a mask's point ``depths`` (K,)."""
    if len(depths) == 0:
        return np.zeros(0, dtype=bool)
    order = np.argsort(depths)
    sorted_d = depths[order]
    breaks = np.flatnonzero(np.diff(sorted_d) > config.depth_gap + config.depth_gap_share * sorted_d[1:])
    starts = np.concatenate([[0], breaks + 1])
    ends = np.concatenate([breaks + 1, [len(sorted_d)]])
    sizes = ends - starts
    # The mask's object is in front of whatever its edges let through: the nearest cluster
    # with a fair share of the points, else the biggest.
    fair = np.flatnonzero(sizes >= max(config.min_cluster_points, config.min_cluster_share * len(depths)))
    k = int(fair[0]) if len(fair) else int(np.argmax(sizes))
    keep = np.zeros(len(depths), dtype=bool)
    keep[order[starts[k]:ends[k]]] = True
    return keep


def point_instances(
    points: np.ndarray, calib: Calibration, image_size: tuple[int, int], instances: list[Instance],
    config: FusionConfig = FusionConfig(), ground: np.ndarray | None = None,
) -> np.ndarray:
    """Return the instance index (N,) int32 of each point, -1 for none or out of view.

    ``ground`` (N,) bool: ground points seen through a mask are road, never the object.
    Masks overlap where one object hides part of another: instances take their points
    nearest first, and a point taken by a nearer instance is not offered to the ones behind.
    """
    return instances_of_projected(project_points(points, calib, image_size), instances, config, ground)


def instances_of_projected(
    projection: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray], instances: list[Instance],
    config: FusionConfig = FusionConfig(), ground: np.ndarray | None = None,
) -> np.ndarray:
    """:func:`point_instances` for points already projected by :func:`project_points`."""
    cols, rows, depth, in_view = projection
    ids = np.full(len(in_view), -1, dtype=np.int32)
    visible = np.flatnonzero(in_view if ground is None else in_view & ~ground)
    members = [visible[inst.mask[rows[visible], cols[visible]]] for inst in instances]
    first_depth = [float(np.median(depth[m][dominant_depth(depth[m], config)])) if len(m) else np.inf
                   for m in members]
    for k in np.argsort(first_depth, kind="stable"):
        free = members[k][ids[members[k]] < 0]
        if len(free):
            ids[free[dominant_depth(depth[free], config)]] = k
    return ids
