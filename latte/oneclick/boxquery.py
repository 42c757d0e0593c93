"""Which of a frame's points lie in an oriented box (or outside all of some), compiled (numba).

The points are sorted by x once per frame; a box's query scans the slab of x its
footprint spans (two binary searches) and tests each point there against the box in
its own axes, the test :meth:`latte.geometry.Box3D.contains` makes.  Tracking asks
this for every track's search region, the other tracks' boxes and the hidden check:
the KD-tree ball around a near van holds forty thousand points, which a ball query
hands back as a Python list (milliseconds) before any test is made.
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


def warm_up() -> None:
    """Compile (or load from numba's cache) the kernel on a handful of points."""
    xyz = np.array([[0.0, 0.0, 0.0], [1.0, 0.5, 0.2]])
    box = Box3D((0.5, 0.0, 0.0), (2.0, 2.0, 2.0), 0.3)
    SortedPoints(xyz).in_box(box)
    outside(xyz, [box])
