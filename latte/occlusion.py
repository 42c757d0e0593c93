"""How much of a box the sensor's rays saw, and how much something nearer hid: KITTI's occlusion
level measured from the scan.

Rays are cast from the sensor through the box's silhouette on an angular grid (``step_deg``).  A
ray is *measured* where the scan has a return in its grid cell; it is *hidden* where that cell's
nearest return (ground left out) lies more than ``margin`` in front of where the ray enters the
box.  The hidden share of the measured rays gives the level, as KITTI's labels have it: 0 fully
visible, 1 partly occluded, 2 largely occluded, 3 unknown (too few measured rays: out of the
scanner's view, or the sensor inside the box).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from latte.geometry import Box3D

PARTLY, LARGELY = 0.1, 0.5  # hidden share from which a box is partly / largely occluded
MIN_RAYS = 3  # measured rays below which the level is unknown


@dataclass(frozen=True)
class Occlusion:
    """``level`` (0-3), the hidden ``share`` of the measured rays (None where unknown) and how many
    rays were ``measured``."""

    level: int
    share: float | None
    measured: int


def level_of(share: float | None) -> int:
    if share is None:
        return 3
    return 0 if share < PARTLY else 1 if share < LARGELY else 2


class RayImage:
    """A scan's returns by direction from the sensor (azimuth, elevation, range), ground left out;
    computed once a frame, asked for each of its boxes."""

    def __init__(self, points: np.ndarray, ground: np.ndarray | None = None, step_deg: float = 0.4,
                 margin: float = 0.3):
        xyz = np.asarray(points, dtype=np.float64)[:, :3]
        if ground is not None:
            xyz = xyz[~np.asarray(ground, dtype=bool)]
        self.range = np.linalg.norm(xyz, axis=1)
        self.azimuth = np.arctan2(xyz[:, 1], xyz[:, 0])
        self.elevation = np.arctan2(xyz[:, 2], np.hypot(xyz[:, 0], xyz[:, 1]))
        self.step = math.radians(step_deg)
        self.margin = margin

    def occlusion(self, box: Box3D, max_rays: int = 4000) -> Occlusion:
        """The box's occlusion as the scan saw it."""
        corners = box.corners()
        centre_az = math.atan2(box.center[1], box.center[0])
        rel = np.angle(np.exp(1j * (np.arctan2(corners[:, 1], corners[:, 0]) - centre_az)))
        el = np.arctan2(corners[:, 2], np.hypot(corners[:, 0], corners[:, 1]))
        if rel.max() - rel.min() > math.pi / 2 or np.hypot(*box.center[:2]) < 1.0:
            return Occlusion(3, None, 0)  # the sensor in or beside the box: no silhouette to speak of
        step = max(self.step, math.sqrt((rel.max() - rel.min()) * (el.max() - el.min()) / max_rays))
        az_grid = np.arange(rel.min(), rel.max() + step / 2, step)
        el_grid = np.arange(el.min(), el.max() + step / 2, step)
        az, elev = (a.ravel() for a in np.meshgrid(az_grid, el_grid, indexing="ij"))
        entry = _entry(box, centre_az + az, elev)
        hit = np.isfinite(entry)
        # The scan's nearest return in each ray's cell.
        d_az = np.angle(np.exp(1j * (self.azimuth - centre_az)))
        near = ((d_az >= az_grid[0] - step / 2) & (d_az < az_grid[-1] + step / 2)
                & (self.elevation >= el_grid[0] - step / 2) & (self.elevation < el_grid[-1] + step / 2))
        ia = np.clip(np.round((d_az[near] - az_grid[0]) / step).astype(int), 0, len(az_grid) - 1)
        ie = np.clip(np.round((self.elevation[near] - el_grid[0]) / step).astype(int), 0, len(el_grid) - 1)
        nearest = np.full(len(az_grid) * len(el_grid), np.inf)
        np.minimum.at(nearest, ia * len(el_grid) + ie, self.range[near])
        measured = hit & np.isfinite(nearest)
        n = int(np.count_nonzero(measured))
        if n < MIN_RAYS:
            return Occlusion(3, None, n)
        hidden = measured & (nearest < entry - self.margin)
        share = float(np.count_nonzero(hidden) / n)
        return Occlusion(level_of(share), share, n)


def _entry(box: Box3D, azimuth: np.ndarray, elevation: np.ndarray) -> np.ndarray:
    """Where each ray from the sensor (at the origin) enters the box (m along it); inf where it misses."""
    d = np.column_stack([np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth),
                         np.sin(elevation)])
    c, s = math.cos(box.yaw), math.sin(box.yaw)
    to_box = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])  # world -> box axes
    origin = to_box @ (-np.asarray(box.center, dtype=np.float64))
    direction = d @ to_box.T
    half = np.asarray(box.size, dtype=np.float64) / 2
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (-half - origin) / direction
        t2 = (half - origin) / direction
    t_near = np.nanmax(np.minimum(t1, t2), axis=1)
    t_far = np.nanmin(np.maximum(t1, t2), axis=1)
    return np.where((t_near <= t_far) & (t_far > 0), np.maximum(t_near, 0.0), np.inf)
