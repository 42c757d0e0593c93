"""Oriented 3D boxes in the LiDAR frame: corners, point membership and IoU.

Frame: KITTI Velodyne, x forward, y left, z up, metres.  A box has its
``center`` at the geometric centre, ``size`` = (length, width, height) with
length along the heading, and ``yaw`` in radians about +z from +x, wrapped to
(-pi, pi].  This is the only box representation in the library; camera-frame
KITTI labels are converted at the file-format edge (``latte.labels``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from shapely.geometry import Polygon


def turned_around(box: Box3D) -> Box3D:
    """The box facing the other way: the same place and size, its heading turned 180 degrees."""
    return Box3D(box.center, box.size, wrap_angle(box.yaw + math.pi))


def wrap_angle(angle: float | np.ndarray) -> float | np.ndarray:
    """Wrap radians to (-pi, pi]; angles already there come back unchanged, bit for bit."""
    if isinstance(angle, float):  # one angle (the common case): no array round trip
        if -math.pi < angle <= math.pi:
            return float(angle)
        return math.pi - float(np.mod(math.pi - angle, 2 * math.pi))
    a = np.asarray(angle, dtype=np.float64)
    wrapped = np.where((a > -np.pi) & (a <= np.pi), a, np.pi - np.mod(np.pi - a, 2 * np.pi))
    return float(wrapped) if np.ndim(wrapped) == 0 else wrapped


@dataclass(frozen=True)
class Box3D:
    """An oriented box: centre (3,), size (l, w, h) and yaw about +z, LiDAR frame."""

    center: tuple[float, float, float]
    size: tuple[float, float, float]
    yaw: float

    def __post_init__(self) -> None:
        center = tuple(float(v) for v in self.center)
        size = tuple(float(v) for v in self.size)
        if len(center) != 3 or len(size) != 3:
            raise ValueError(f"center and size need 3 values, got {center!r} and {size!r}")
        if not all(math.isfinite(v) for v in (*center, *size, float(self.yaw))):
            raise ValueError(f"box values must be finite, got center={center} size={size} yaw={self.yaw}")
        if min(size) <= 0:
            raise ValueError(f"box size must be positive, got {size}")
        object.__setattr__(self, "center", center)
        object.__setattr__(self, "size", size)
        object.__setattr__(self, "yaw", wrap_angle(float(self.yaw)))

    @property
    def bottom_z(self) -> float:
        return self.center[2] - self.size[2] / 2

    @property
    def top_z(self) -> float:
        return self.center[2] + self.size[2] / 2

    def rotation(self) -> np.ndarray:
        """Return the (3, 3) rotation taking box coordinates to the LiDAR frame."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def bev_corners(self) -> np.ndarray:
        """Return the (4, 2) footprint corners, counter-clockwise, LiDAR x-y."""
        l, w, _ = self.size
        local = np.array([[l, w], [-l, w], [-l, -w], [l, -w]]) / 2
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        rot = np.array([[c, -s], [s, c]])
        return local @ rot.T + np.asarray(self.center[:2])

    def corners(self) -> np.ndarray:
        """Return the (8, 3) corners: the four bottom ones, then the four top ones."""
        bev = self.bev_corners()
        bottom = np.column_stack([bev, np.full(4, self.bottom_z)])
        top = np.column_stack([bev, np.full(4, self.top_z)])
        return np.vstack([bottom, top])

    def to_local(self, xyz: np.ndarray) -> np.ndarray:
        """Express (N, 3) LiDAR points in box coordinates (origin at the centre).  Written out, not as
        a product with :meth:`rotation`: the compiled queries (:mod:`latte.oneclick.boxquery`) make
        the same operations, so a point on a face is inside for both or for neither."""
        xyz = np.asarray(xyz, dtype=np.float64)
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        dx, dy = xyz[:, 0] - self.center[0], xyz[:, 1] - self.center[1]
        return np.column_stack([dx * c + dy * s, dy * c - dx * s, xyz[:, 2] - self.center[2]])

    def contains(self, xyz: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Return an (N,) bool mask of the points inside the box grown by ``margin`` m."""
        return within(self.to_local(xyz), np.asarray(self.size) / 2 + margin)

    def volume(self) -> float:
        return self.size[0] * self.size[1] * self.size[2]


def within(local: np.ndarray, half) -> np.ndarray:
    """Which of (N, D) coordinates lie within ``half`` ((D,) or a number) of zero along every axis,
    ``|local| <= half``, (N,) bool.  Axis by axis: numpy's ``all(axis=1)`` over a few columns
    costs ten times as much."""
    half = np.broadcast_to(np.asarray(half, dtype=np.float64), (local.shape[1],))
    out = np.abs(local[:, 0]) <= half[0]
    for k in range(1, local.shape[1]):
        out &= np.abs(local[:, k]) <= half[k]
    return out


def _footprint(box: Box3D) -> Polygon:
    return Polygon(box.bev_corners())


def footprints_apart(a: Box3D, b: Box3D) -> bool:
    """Whether two footprints cannot touch: their centres are farther apart than their half-diagonals
    (most pairs a frame's boxes make; no polygons needed to tell)."""
    reach = (math.hypot(a.size[0], a.size[1]) + math.hypot(b.size[0], b.size[1])) / 2
    return math.hypot(a.center[0] - b.center[0], a.center[1] - b.center[1]) > reach


def bev_iou(a: Box3D, b: Box3D) -> float:
    """Return the bird's-eye-view IoU of two boxes' footprints."""
    if footprints_apart(a, b):
        return 0.0
    pa, pb = _footprint(a), _footprint(b)
    inter = pa.intersection(pb).area
    union = pa.area + pb.area - inter
    return float(inter / union) if union > 0 else 0.0


def bev_overlap(a: Box3D, b: Box3D) -> float:
    """Return the share of the smaller footprint that the other covers (bird's-eye view): 1 when
    one box lies inside the other, whatever their sizes."""
    if footprints_apart(a, b):
        return 0.0
    pa, pb = _footprint(a), _footprint(b)
    smaller = min(pa.area, pb.area)
    return float(pa.intersection(pb).area / smaller) if smaller > 0 else 0.0


def iou_3d(a: Box3D, b: Box3D) -> float:
    """Return the 3D IoU of two boxes rotated about z only."""
    inter_area = _footprint(a).intersection(_footprint(b)).area
    dz = min(a.top_z, b.top_z) - max(a.bottom_z, b.bottom_z)
    inter = inter_area * max(dz, 0.0)
    union = a.volume() + b.volume() - inter
    return float(inter / union) if union > 0 else 0.0
