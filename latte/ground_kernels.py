"""Compiled kernels of the ground removal (numba): the plane iteration and the per-point height.

The ground is fitted and applied once per scan, on every scan a recording serves (one-click,
proposals, odometry's ground filter).  In numpy each of the iteration's few dozen steps is an
array call on about a thousand points, and the per-point height takes a dozen passes over the
whole scan (the azimuth alone an ``arctan2``); compiled, the iteration is one loop over the
sample per step and the height one pass over the scan.  The arithmetic is the numpy version's:
:mod:`latte.ground` documents the algorithm.
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def segment_ids(x, y, ring_edges, sectors, out):  # pragma: no cover - compiled
    """Write each position's segment id (ring * sectors + sector) into ``out``.

    ``ring_edges`` (R,) float64 are the rings' outer radii, increasing.  The sector is
    ``floor((atan2(y, x) + pi) * sectors / 2 pi)`` (the last one holding angle pi itself).  Where
    ``sectors`` is a multiple of 4 the quadrant comes from the signs and the sector within it from
    comparisons with the boundaries' directions: no ``atan2`` per point.
    """
    edges2 = ring_edges * ring_edges
    per_quadrant = sectors // 4
    quartered = sectors % 4 == 0
    cos_b = np.empty(max(per_quadrant - 1, 0))
    sin_b = np.empty(max(per_quadrant - 1, 0))
    for j in range(per_quadrant - 1):
        beta = (j + 1) * (0.5 * math.pi) / per_quadrant
        cos_b[j] = math.cos(beta)
        sin_b[j] = math.sin(beta)
    scale = sectors / (2.0 * math.pi)
    for i in range(len(x)):
        xi, yi = float(x[i]), float(y[i])
        r2 = xi * xi + yi * yi
        ring = 0
        for e in edges2:
            if r2 > e:
                ring += 1
        if sectors == 1:
            sector = 0
        elif quartered and xi != 0.0 and yi != 0.0:
            # Quadrants from -pi: [-pi, -pi/2) 0, [-pi/2, 0) 1, [0, pi/2) 2, [pi/2, pi] 3, each turned
            # onto the first one as (u, v), u > 0 and v > 0 (the angle from u towards v); a point on
            # an axis takes the atan2 below, whose signed zeros say which side it lies on.
            if yi < 0.0:
                if xi < 0.0:
                    quadrant, u, v = 0, -xi, -yi
                else:
                    quadrant, u, v = 1, -yi, xi
            elif xi > 0.0:
                quadrant, u, v = 2, xi, yi
            else:
                quadrant, u, v = 3, yi, -xi
            sub = 0
            for j in range(per_quadrant - 1):
                if v * cos_b[j] >= u * sin_b[j]:
                    sub += 1
            sector = quadrant * per_quadrant + sub
        else:
            sector = min(int((math.atan2(yi, xi) + math.pi) * scale), sectors - 1)
        out[i] = ring * sectors + sector


@numba.njit(cache=True, nogil=True)
def heights(xyz, coefficients, ring_edges, sectors, out):  # pragma: no cover - compiled
    """Write each (N, 3+) point's signed height above its segment's plane into ``out`` (N,)."""
    n = len(xyz)
    segment = np.empty(n, dtype=np.int64)
    segment_ids(xyz[:, 0], xyz[:, 1], ring_edges, sectors, segment)
    for i in range(n):
        s = segment[i]
        out[i] = (xyz[i, 0] * coefficients[s, 0] + xyz[i, 1] * coefficients[s, 1]
                  + xyz[i, 2] * coefficients[s, 2] + coefficients[s, 3])


@numba.njit(cache=True, nogil=True)
def fit_planes(xyz, segment, n_segments, sample, max_iterations, tolerance, fit_threshold):  # pragma: no cover
    """The seed's iteration, all segments at once; see :func:`latte.ground.fit_planes`."""
    coef = np.full((n_segments, 4), np.nan)
    support = np.zeros(n_segments)
    sample = sample.copy()
    n_points = len(xyz)
    for _ in range(max_iterations):
        # Per segment: the count and the sums of x, y, z and of their products.
        sums = np.zeros((n_segments, 10))
        for i in range(n_points):
            if sample[i]:
                s = segment[i]
                x, y, z = xyz[i, 0], xyz[i, 1], xyz[i, 2]
                sums[s, 0] += 1.0
                sums[s, 1] += x
                sums[s, 2] += y
                sums[s, 3] += z
                sums[s, 4] += x * x
                sums[s, 5] += x * y
                sums[s, 6] += x * z
                sums[s, 7] += y * y
                sums[s, 8] += y * z
                sums[s, 9] += z * z
        new = np.full((n_segments, 4), np.nan)
        any_ok = False
        moved = 0.0
        for s in range(n_segments):
            n = sums[s, 0]
            if n < 3:
                continue
            any_ok = True
            mx, my, mz = sums[s, 1] / n, sums[s, 2] / n, sums[s, 3] / n
            cov = np.empty((3, 3))
            cov[0, 0] = sums[s, 4] / n - mx * mx
            cov[0, 1] = cov[1, 0] = sums[s, 5] / n - mx * my
            cov[0, 2] = cov[2, 0] = sums[s, 6] / n - mx * mz
            cov[1, 1] = sums[s, 7] / n - my * my
            cov[1, 2] = cov[2, 1] = sums[s, 8] / n - my * mz
            cov[2, 2] = sums[s, 9] / n - mz * mz
            _, vectors = np.linalg.eigh(cov)
            sign = -1.0 if vectors[2, 0] < 0 else 1.0
            nx, ny, nz = vectors[0, 0] * sign, vectors[1, 0] * sign, vectors[2, 0] * sign
            new[s, 0], new[s, 1], new[s, 2] = nx, ny, nz
            new[s, 3] = -(nx * mx + ny * my + nz * mz)
            for k in range(4):
                d = abs(new[s, k] - coef[s, k])
                if not math.isfinite(coef[s, k]):
                    moved = math.inf
                elif d > moved:
                    moved = d
        if not any_ok:
            break
        coef = new
        support = sums[:, 0].copy()
        if moved <= tolerance:
            break
        for i in range(n_points):
            s = segment[i]
            h = xyz[i, 0] * coef[s, 0] + xyz[i, 1] * coef[s, 1] + xyz[i, 2] * coef[s, 2] + coef[s, 3]
            sample[i] = abs(h) < fit_threshold  # False where the segment has no plane (NaN)
    return coef, support


def warm_up() -> None:
    """Compile (or load from numba's cache) the kernels for the dtypes the tool passes them."""
    edges = np.array([1.0])
    xyz = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.1]])
    fit_planes(xyz, np.zeros(4, np.intp), 1, np.ones(4, np.bool_), 2, 1e-2, 0.25)
    coef = np.array([[0.0, 0.0, 1.0, 0.0]] * 8)
    scan = np.column_stack([xyz, np.ones(4)])
    for dtype in (np.float32, np.float64):
        for points in (xyz.astype(dtype), scan.astype(dtype)[:, :3]):  # contiguous, and a scan's columns
            heights(points, coef.astype(dtype), edges, 4, np.empty(4, dtype))
            segment_ids(points[:, 0], points[:, 1], edges, 4, np.empty(4, np.uint8))
