"""Compiled neighbour search and cluster growth over a frame's voxels (numba).

The cells (see :class:`latte.oneclick.index.Voxels`) are bucketed on a uniform grid of
``GRID`` m (clustering metric), sorted so that each grid column's cells are contiguous:
the cells within ``r`` of a point are found by a binary search per grid column the
ball touches and a distance test on what those columns hold.  A cell is within ``r``
where its squared distance is at most ``r * r``, the test a KD-tree ball query makes.

Cluster growth from a seed runs in compiled code wave by wave, as DBSCAN grows: the
frontier's core cells (their neighbourhood counts ``min_samples`` points) reach their
neighbours, which make the next frontier.  Growing a hedge row until it is refused
visits ten thousand cells; in Python each visit is a KD-tree query and list joining
(40-80 ms a refusal), here it is a few milliseconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

GRID = 0.5  # m (clustering metric): the buckets' side; a near cell's ball (0.16 m) touches 2 x 2 columns
MAX_COLUMNS = 1 << 22  # the (x, y) columns' table holds at most this many: a cloud kilometres across
#                        (stray far points, a file in millimetres) gets bigger buckets, not gigabytes

GROWN, TOO_MANY_POINTS, TOO_WIDE = 0, 1, 2  # how a growth ended


@dataclass(frozen=True)
class CellGrid:
    """Cells (M, 3) bucketed for ball queries: ``order`` the cells sorted by grid key, ``ordered`` their
    centroids in that order, ``keys`` those keys (sorted), ``columns`` where each (x, y) column of
    buckets starts in them (the last entry: their end), the grid's ``origin`` (3,) and ``dims`` (3,)
    in buckets."""

    centroid: np.ndarray
    ordered: np.ndarray
    order: np.ndarray
    keys: np.ndarray
    columns: np.ndarray
    origin: np.ndarray
    dims: np.ndarray
    size: float  # m: the buckets' side (GRID, or bigger for a cloud too wide for MAX_COLUMNS columns)

    @classmethod
    def build(cls, centroid: np.ndarray) -> CellGrid:
        centroid = np.ascontiguousarray(centroid, dtype=np.float64)
        if len(centroid) == 0:
            empty = np.zeros(0, np.int64)
            return cls(centroid, centroid, empty, empty, np.zeros(2, np.int64), np.zeros(3), np.ones(3, np.int64), GRID)
        origin = centroid.min(axis=0)
        size = GRID
        while True:
            buckets = np.floor((centroid - origin) / size).astype(np.int64)
            dims = buckets.max(axis=0) + 1
            if dims[0] * dims[1] <= MAX_COLUMNS:
                break
            size *= 2
        key = (buckets[:, 0] * dims[1] + buckets[:, 1]) * dims[2] + buckets[:, 2]
        order = np.argsort(key, kind="stable")
        keys = key[order]
        columns = np.searchsorted(keys, np.arange(dims[0] * dims[1] + 1) * dims[2])
        return cls(centroid, np.ascontiguousarray(centroid[order]), order, keys, columns, origin, dims, size)

    @property
    def parts(self) -> tuple:
        """The arrays the compiled queries take."""
        return self.ordered, self.order, self.keys, self.columns, self.origin, self.dims, self.size

    def within(self, xyz: np.ndarray, radius: float) -> np.ndarray:
        """The cells (ascending) whose centroid is within ``radius`` of (3,) ``xyz``."""
        found = np.empty(len(self.order), dtype=np.int64)
        n = _ball(self.parts, np.asarray(xyz, dtype=np.float64), float(radius), found, 0)
        return np.sort(found[:n])

    def core(self, cells: np.ndarray, count: np.ndarray, radius: np.ndarray, min_samples: int) -> np.ndarray:
        """(len(cells),) bool: which ``cells`` have at least ``min_samples`` points (``count`` per cell)
        within their ``radius`` (per cell)."""
        return _core(self.centroid, self.parts, np.asarray(cells, dtype=np.int64), count, radius, min_samples)

    def grow(self, start: int, count: np.ndarray, radius: np.ndarray, min_samples: int, max_points: int,
             max_extent: float) -> tuple[np.ndarray, int]:
        """``(membership (M,) bool, how it ended)`` of the cluster grown from core cell ``start``:
        GROWN, or TOO_MANY_POINTS / TOO_WIDE where it passed ``max_points`` points or ``max_extent`` m
        across (horizontally) and the growth stopped there."""
        member = np.zeros(len(self.order), dtype=np.bool_)
        status = _grow(self.centroid, self.parts, int(start), count, radius, int(min_samples), int(max_points),
                       float(max_extent), member)
        return member, int(status)


def warm_up() -> None:
    """Compile (or load from numba's cache) every kernel on a handful of cells: the first click of
    a fresh install otherwise waits seconds for the compiler."""
    grid = CellGrid.build(np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0]]))
    count, radius = np.ones(3, dtype=np.int64), np.full(3, 0.2)
    grid.within(np.zeros(3), 0.2)
    grid.core(np.arange(3), count, radius, 2)
    grid.grow(0, count, radius, 2, 100, 10.0)


@numba.njit(cache=True, nogil=True)
def _ball(grid, xyz, radius, out, n):  # pragma: no cover - compiled
    """Append to ``out`` from position ``n`` the cells within ``radius`` of ``xyz``; the new length.
    ``grid``: :attr:`CellGrid.parts`."""
    ordered, order, keys, columns, origin, dims, size = grid
    x0 = max(0, int(math.floor((xyz[0] - radius - origin[0]) / size)))
    x1 = min(dims[0] - 1, int(math.floor((xyz[0] + radius - origin[0]) / size)))
    y0 = max(0, int(math.floor((xyz[1] - radius - origin[1]) / size)))
    y1 = min(dims[1] - 1, int(math.floor((xyz[1] + radius - origin[1]) / size)))
    z0 = max(0, int(math.floor((xyz[2] - radius - origin[2]) / size)))
    z1 = min(dims[2] - 1, int(math.floor((xyz[2] + radius - origin[2]) / size)))
    r2 = radius * radius
    for ix in range(x0, x1 + 1):
        for iy in range(y0, y1 + 1):
            base = (ix * dims[1] + iy) * dims[2]
            first, last = columns[ix * dims[1] + iy], columns[ix * dims[1] + iy + 1]
            if first == last:
                continue
            column = keys[first:last]
            a = first + np.searchsorted(column, base + z0, side="left")
            b = first + np.searchsorted(column, base + z1, side="right")
            for p in range(a, b):
                dx = ordered[p, 0] - xyz[0]
                dy = ordered[p, 1] - xyz[1]
                dz = ordered[p, 2] - xyz[2]
                if dx * dx + dy * dy + dz * dz <= r2:
                    out[n] = order[p]
                    n += 1
    return n


@numba.njit(cache=True, nogil=True)
def _core(centroid, grid, cells, count, radius, min_samples):  # pragma: no cover - compiled
    out = np.zeros(len(cells), dtype=np.bool_)
    found = np.empty(len(centroid), dtype=np.int64)
    for i in range(len(cells)):
        c = cells[i]
        n = _ball(grid, centroid[c], radius[c], found, 0)
        total = 0
        for j in range(n):
            total += count[found[j]]
        out[i] = total >= min_samples
    return out


@numba.njit(cache=True, nogil=True)
def _grow(centroid, grid, start, count, radius, min_samples, max_points, max_extent,
          member):  # pragma: no cover - compiled
    m = len(centroid)
    found = np.empty(m, dtype=np.int64)
    frontier = np.empty(m, dtype=np.int64)
    following = np.empty(m, dtype=np.int64)
    reached = np.zeros(m, dtype=np.bool_)
    member[start] = True
    frontier[0] = start
    size = 1
    total = count[start]
    lo_x = hi_x = centroid[start, 0]
    lo_y = hi_y = centroid[start, 1]
    while size > 0:
        any_core = False
        nxt = 0
        for i in range(size):
            c = frontier[i]
            n = _ball(grid, centroid[c], radius[c], found, 0)
            held = 0
            for j in range(n):
                held += count[found[j]]
            if held < min_samples:
                continue  # a border cell: in the cluster, reaching nothing
            any_core = True
            for j in range(n):
                d = found[j]
                if not member[d] and not reached[d]:
                    reached[d] = True
                    following[nxt] = d
                    nxt += 1
        if not any_core:
            break
        for i in range(nxt):
            d = following[i]
            reached[d] = False
            member[d] = True
            frontier[i] = d
            total += count[d]
        size = nxt
        if total > max_points:
            return TOO_MANY_POINTS
        for i in range(size):
            d = frontier[i]
            lo_x = min(lo_x, centroid[d, 0])
            hi_x = max(hi_x, centroid[d, 0])
            lo_y = min(lo_y, centroid[d, 1])
            hi_y = max(hi_y, centroid[d, 1])
        if size > 0 and max(hi_x - lo_x, hi_y - lo_y) > max_extent:
            return TOO_WIDE
    return GROWN
