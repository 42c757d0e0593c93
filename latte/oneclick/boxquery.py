"""Which of a frame's points lie in an oriented box (or outside all of some), compiled (numba).

The points are sorted by x once per frame; a box's query scans the slab of x its
footprint spans (two binary searches) and tests each point there against the box in
its own axes, the test :meth:`latte.geometry.Box3D.contains` makes.  Tracking asks
this for every track's search region, the other tracks' boxes and the hidden check:
the KD-tree ball around a near van holds forty thousand points, which a ball query
hands back as a Python list (milliseconds) before any test is made.

:func:`ray_counts` is the see-through test of one-click's box growth: which of the rays
in a region's directions crossed it, ended short of it or in it; :func:`rays_cross` the same
slab test for given rays (tracking's look at the strip a re-fit left).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from latte.geometry import Box3D


class SortedPoints:
    """(N, 3) points sorted by x, for :meth:`in_box` queries.  Positions are those of the points
    as given."""

    def __init__(self, xyz: np.ndarray):
        xyz = np.asarray(xyz, dtype=np.float64)
        self.order = np.argsort(xyz[:, 0], kind="stable")
        self.xyz = np.ascontiguousarray(xyz[self.order])
        self.x = np.ascontiguousarray(self.xyz[:, 0])

    def in_box(self, box: Box3D, margin: float = 0.0) -> np.ndarray:
        """The positions (ascending) of the points in ``box`` grown by ``margin`` m on every side."""
        half = np.asarray(box.size, dtype=np.float64) / 2 + margin
        c, s = math.cos(box.yaw), math.sin(box.yaw)
        reach = abs(c) * half[0] + abs(s) * half[1]  # the footprint's half-extent along x
        lo = int(np.searchsorted(self.x, box.center[0] - reach, side="left"))
        hi = int(np.searchsorted(self.x, box.center[0] + reach, side="right"))
        found = _members(self.xyz, lo, hi, float(box.center[0]), float(box.center[1]), float(box.center[2]), c, s,
                         float(half[0]), float(half[1]), float(half[2]))
        return np.sort(self.order[found])


def outside(xyz: np.ndarray, boxes: list[Box3D]) -> np.ndarray:
    """Which of (M, 3) points lie outside every one of ``boxes``, (M,) bool."""
    params = np.array([[*b.center, math.cos(b.yaw), math.sin(b.yaw), *(np.asarray(b.size) / 2)] for b in boxes],
                      dtype=np.float64).reshape(-1, 8)
    return _outside(np.ascontiguousarray(xyz, dtype=np.float64), params)


@numba.njit(cache=True, nogil=True)
def _outside(xyz, boxes):  # pragma: no cover - compiled
    """(M,) bool: which rows of (M, 3) ``xyz`` lie in none of the (K, 8) ``boxes`` (centre, cos and sin
    of the yaw, half-sides), by the test of :func:`_members`."""
    out = np.ones(len(xyz), dtype=np.bool_)
    for i in range(len(xyz)):
        for k in range(len(boxes)):
            dx = xyz[i, 0] - boxes[k, 0]
            dy = xyz[i, 1] - boxes[k, 1]
            c, s = boxes[k, 3], boxes[k, 4]
            if abs(dx * c + dy * s) <= boxes[k, 5] and abs(dy * c - dx * s) <= boxes[k, 6] \
                    and abs(xyz[i, 2] - boxes[k, 2]) <= boxes[k, 7]:
                out[i] = False
                break
    return out


@numba.njit(cache=True, nogil=True)
def _members(xyz, lo, hi, cx, cy, cz, c, s, hl, hw, hh):  # pragma: no cover - compiled
    """The rows ``lo <= i < hi`` of (N, 3) ``xyz`` within the box centred at ``(cx, cy, cz)``, turned
    by (cos, sin) ``(c, s)``, of half-sides ``(hl, hw, hh)``: ``|local| <= half`` on every axis."""
    out = np.empty(max(hi - lo, 0), dtype=np.int64)
    n = 0
    for i in range(lo, hi):
        dx = xyz[i, 0] - cx
        dy = xyz[i, 1] - cy
        if abs(dx * c + dy * s) > hl or abs(dy * c - dx * s) > hw or abs(xyz[i, 2] - cz) > hh:
            continue
        out[n] = i
        n += 1
    return out[:n]


def ray_counts(azimuth: np.ndarray, elevation: np.ndarray, xyz: np.ndarray, axes: np.ndarray, lo: np.ndarray,
               hi: np.ndarray, z_lo: float, z_hi: float, margin: float, most: int) -> tuple[int, int, int]:
    """What the sensor (the origin) saw of the region ``lo <= xy @ axes.T <= hi`` (2,),
    ``z_lo <= z <= z_hi``, from the rays to the points ``xyz`` (N, 3) sorted by ``azimuth`` (N,),
    with their ``elevation`` (N,): ``(through, hidden, stopped)``, how many of the rays in the
    region's directions (an evenly strided sample of at most ``most``) crossed it and ended at
    least ``margin`` past it, ended at least ``margin`` short of it, or ended in it or near it.  A
    ray parallel to an axis crosses only where the origin lies within that axis's slab; a region
    that holds the sensor, or spans half a turn of directions, counts nothing."""
    return _ray_counts(azimuth, elevation, xyz, np.ascontiguousarray(axes, dtype=np.float64),
                       float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]), float(z_lo), float(z_hi),
                       float(margin), int(most))


@numba.njit(cache=True, nogil=True, error_model="numpy")  # x / 0 is +-inf or nan, as in numpy
def _ray_counts(azimuth, elevation, xyz, axes, lo0, lo1, hi0, hi1, z_lo, z_hi, margin, most):  # pragma: no cover
    cu = np.array([lo0, lo0, hi0, hi0])
    cv = np.array([lo1, hi1, lo1, hi1])
    reach = np.empty(4)
    rel = np.empty(4)
    mid = 0.0
    for k in range(4):
        x = cu[k] * axes[0, 0] + cv[k] * axes[1, 0]
        y = cu[k] * axes[0, 1] + cv[k] * axes[1, 1]
        reach[k] = math.hypot(x, y)
        angle = math.atan2(y, x)
        if k == 0:
            mid = angle
        rel[k] = (angle - mid + np.pi) % (2 * np.pi) - np.pi
    if reach.min() < 1e-9 or rel.max() - rel.min() >= np.pi:
        return 0, 0, 0
    a, b = mid + rel.min(), mid + rel.max()
    r_min, r_max = reach.min(), reach.max()
    up_lo = min(math.atan2(z_lo, r_min), math.atan2(z_lo, r_max))
    up_hi = max(math.atan2(z_hi, r_min), math.atan2(z_hi, r_max))
    bounds = np.empty((2, 2), dtype=np.int64)
    n_spans = 2
    if a < -np.pi:  # the span wraps past +-pi (as FrameIndex._azimuth_spans splits it)
        starts, stops = (-np.pi, a + 2 * np.pi), (b, np.pi)
    elif b > np.pi:
        starts, stops = (a, -np.pi), (np.pi, b - 2 * np.pi)
    else:
        starts, stops, n_spans = (a, a), (b, b), 1
    for s in range(n_spans):
        bounds[s, 0] = np.searchsorted(azimuth, starts[s])
        bounds[s, 1] = np.searchsorted(azimuth, stops[s])
    n = 0
    for s in range(n_spans):
        for i in range(bounds[s, 0], bounds[s, 1]):
            if up_lo <= elevation[i] <= up_hi:
                n += 1
    stride = max(1, -(-n // most))
    low = np.array([lo0, lo1, z_lo])
    high = np.array([hi0, hi1, z_hi])
    d = np.empty(3)
    through = hidden = crossing = 0
    k = -1
    for s in range(n_spans):
        for i in range(bounds[s, 0], bounds[s, 1]):
            if not (up_lo <= elevation[i] <= up_hi):
                continue
            k += 1
            if k % stride:
                continue
            d[0] = xyz[i, 0] * axes[0, 0] + xyz[i, 1] * axes[0, 1]
            d[1] = xyz[i, 0] * axes[1, 0] + xyz[i, 1] * axes[1, 1]
            d[2] = xyz[i, 2]
            crosses, t_in, t_out = _slab(d, low, high)
            if not crosses:
                continue
            length = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
            crossing += 1
            if (1.0 - t_out) * length >= margin:
                through += 1
            if (t_in - 1.0) * length >= margin:
                hidden += 1
    return through, hidden, crossing - through - hidden


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _slab(d, low, high):  # pragma: no cover - compiled
    """Whether the ray from the origin along ``d`` (3,) (its end at ``t = 1``) enters the box
    ``low <= x <= high`` (3,) ahead of the origin, and where it enters and leaves it ``(t_in,
    t_out)``.  A ray parallel to an axis crosses only where the origin lies within that slab."""
    t_in, t_out = -np.inf, np.inf
    for ax in range(3):
        t1, t2 = low[ax] / d[ax], high[ax] / d[ax]
        if np.isfinite(t1) and np.isfinite(t2):
            t_in = max(t_in, min(t1, t2))
            t_out = min(t_out, max(t1, t2))
        elif low[ax] > 0 or high[ax] < 0:
            return False, t_in, t_out
    return t_in <= t_out and t_in > 0, t_in, t_out


def rays_cross(ends: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """(M,) bool: which rays from the origin to the points ``ends`` (M, 3) cross the box
    ``low <= x <= high`` (3,) before they end (the test of :func:`ray_counts`)."""
    return _rays_cross(np.ascontiguousarray(ends, dtype=np.float64), np.asarray(low, dtype=np.float64),
                       np.asarray(high, dtype=np.float64))


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _rays_cross(ends, low, high):  # pragma: no cover - compiled
    out = np.zeros(len(ends), dtype=np.bool_)
    for i in range(len(ends)):
        crosses, _, t_out = _slab(ends[i], low, high)
        out[i] = crosses and t_out < 1.0
    return out


def warm_up() -> None:
    """Compile (or load from numba's cache) the kernels on a handful of points."""
    xyz = np.array([[0.0, 0.0, 0.0], [1.0, 0.5, 0.2]])
    box = Box3D((0.5, 0.0, 0.0), (2.0, 2.0, 2.0), 0.3)
    SortedPoints(xyz).in_box(box)
    outside(xyz, [box])
    ray_counts(np.zeros(2), np.zeros(2), xyz, np.eye(2), np.array([0.2, -1.0]), np.array([0.6, 1.0]), -1.0, 1.0,
               0.1, 400)
    rays_cross(xyz, np.array([0.2, -1.0, -1.0]), np.array([0.6, 1.0, 1.0]))
