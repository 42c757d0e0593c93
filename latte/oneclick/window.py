"""The repair of merged and sparse vehicle clusters: the prior-sized footprint that best explains them.

A cluster much bigger than a car has merged with a wall, hedge or neighbour; a much
smaller one is a sparse view whose other parts are separate clusters.  Either way the
footprint of the prior's size holding the click is searched that best explains the
points as a solid object: points on its faces turned to the sensor count for it,
points hidden inside it or crowding the free space around it count against it.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from latte.oneclick.config import OneClickConfig


def best_window(
    xyz: np.ndarray, seed: np.ndarray, size: tuple[float, float], config: OneClickConfig,
    sensor: tuple[float, float] = (0.0, 0.0),
) -> np.ndarray:
    """Return the (N,) mask of points in the best prior-sized footprint holding the seed.

    Footprints of ``size`` (length, width) are tried over ``window_yaws`` headings
    in [0, pi) (those within ``window_heading`` where set) and positions on a
    ``window_step`` grid that keep the seed inside.
    A solid object shows the sensor only its near faces, so a footprint scores the
    points within ``window_skin`` of a face turned to the sensor, less
    ``window_penalty`` for each point deeper inside it (those would be hidden
    behind the object) and for each point in a ``window_margin`` band around it
    (an object stands in free space).
    """
    yaws = np.arange(config.window_yaws) * (np.pi / config.window_yaws)
    if config.window_heading is not None:  # a tracked object's re-fit: near its heading only
        off = np.abs((yaws - config.window_heading[0] + np.pi / 2) % np.pi - np.pi / 2)
        if np.any(off <= config.window_heading[1]):
            yaws = yaws[off <= config.window_heading[1]]
    half = np.asarray(size) / 2
    offs_l = np.arange(-half[0], half[0] + 1e-9, config.window_step)
    offs_w = np.arange(-half[1], half[1] + 1e-9, config.window_step)
    rel_all = xyz[:, :2] - seed[:2]
    rel = rel_all[:: max(1, len(rel_all) // config.window_points)]  # scoring needs no more points than this
    rel_sensor = np.asarray(sensor) - seed[:2]
    c, s = np.cos(yaws), np.sin(yaws)
    # Every heading at once: (Y, 2) the window's axes, each point's coordinate along them (Y, N) and
    # where the sensor lies along them (Y,); each window position's ends along each axis (O,).  A
    # window's face turned to the sensor along an axis is its end nearer the sensor (none where the
    # sensor is level with it).  The counts run compiled (_counts).
    axes_u, axes_v = np.stack([c, s], axis=1), np.stack([-s, c], axis=1)
    face_points, grown = _counts(
        np.ascontiguousarray(axes_u @ rel.T), np.ascontiguousarray(axes_v @ rel.T), axes_u @ rel_sensor,
        axes_v @ rel_sensor, offs_l, offs_w, offs_l - half[0], offs_l + half[0], offs_w - half[1],
        offs_w + half[1], float(half[0]), float(half[1]), float(config.window_skin), float(config.window_margin))
    # A footprint's score is (1 + penalty) * face - penalty * grown: its face points count for it, the
    # hidden ones (inside, off both skins) and those in the band around it against it.  Counts are
    # whole numbers: float32 holds them exactly.
    count = np.float32
    score = (1.0 + config.window_penalty) * face_points.astype(count) - config.window_penalty * grown.astype(count)
    y, i, j = np.unravel_index(int(np.argmax(score)), score.shape)  # the first best, heading by heading
    yaw, cu, cv = yaws[y], offs_l[i], offs_w[j]
    axes = np.array([[math.cos(yaw), math.sin(yaw)], [-math.sin(yaw), math.cos(yaw)]])
    local = rel_all @ axes.T
    return (np.abs(local[:, 0] - cu) <= half[0]) & (np.abs(local[:, 1] - cv) <= half[1])


def warm_up() -> None:
    """Compile (or load from numba's cache) the counting kernels on a handful of points."""
    xyz = np.array([[10.0, 0.0, 0.0], [10.5, 0.2, 0.0], [11.0, -0.3, 0.0]])
    best_window(xyz, xyz[0], (1.0, 0.6), OneClickConfig())


@numba.njit(cache=True, nogil=True)
def _span(c, a, first, stop, r):  # pragma: no cover - compiled
    """``[start, end)``: the positions ``first <= i < stop`` of increasing (O,) ``a`` with
    ``abs(c - a[i]) <= r``, found by bisection (``c - a[i]`` only falls as ``i`` grows, rounded or not)."""
    lo, hi = first, stop
    while lo < hi:  # the first with c - a[i] <= r
        mid = (lo + hi) // 2
        if c - a[mid] <= r:
            hi = mid
        else:
            lo = mid + 1
    start = lo
    hi = stop
    while lo < hi:  # the first with c - a[i] < -r
        mid = (lo + hi) // 2
        if c - a[mid] < -r:
            hi = mid
        else:
            lo = mid + 1
    return start, max(start, lo)


@numba.njit(cache=True, nogil=True)
def _add(target, i0, i1, j0, j1):  # pragma: no cover - compiled
    """Add one to the positions [i0, i1) x [j0, j1) of difference array ``target``."""
    if i0 < i1 and j0 < j1:
        target[i0, j0] += 1
        target[i0, j1] -= 1
        target[i1, j0] -= 1
        target[i1, j1] += 1


@numba.njit(cache=True, nogil=True)
def _skin(c, offs, lo, hi, sensor, half, skin):  # pragma: no cover - compiled
    """The window positions whose footprint holds coordinate ``c`` (within ``half`` of their centre
    ``offs``) and whose face turned to the sensor (its ``hi`` end where the sensor lies beyond it,
    its ``lo`` end where before it) lies within ``skin`` of ``c``: ``(in0, in1, a0, a1, b0, b1)``,
    the footprints holding it and the two runs on a skin (the sensor beyond them, then before)."""
    n = len(offs)
    in0, in1 = _span(c, offs, 0, n, half)
    beyond = 0  # the windows the sensor lies beyond: hi < sensor, the first ones
    while beyond < n and sensor > hi[beyond]:
        beyond += 1
    before = beyond  # then those it lies level with, then those it lies before (sensor < lo)
    while before < n and not sensor < lo[before]:
        before += 1
    a0, a1 = _span(c, hi, 0, beyond, skin)
    b0, b1 = _span(c, lo, before, n, skin)
    return in0, in1, max(a0, in0), min(a1, in1), max(b0, in0), min(b1, in1)


@numba.njit(cache=True, nogil=True)
def _counts(coord_u, coord_v, sensor_u, sensor_v, offs_l, offs_w, lo_l, hi_l, lo_w, hi_w, half_l, half_w, skin,
            margin):  # pragma: no cover - compiled
    """For each heading and footprint position (Y, L, W): the points on a face turned to the sensor
    (within ``skin`` of it, inside the footprint) and the points within ``margin`` of the footprint.
    Along each axis a point lies in the footprints (and on the skins, and in the bands) of runs of
    positions: each pair of runs adds a rectangle of positions, summed at the end."""
    n_yaws, n_points = coord_u.shape
    n_l, n_w = len(offs_l), len(offs_w)
    face_points = np.zeros((n_yaws, n_l, n_w), dtype=np.int64)
    grown = np.zeros((n_yaws, n_l, n_w), dtype=np.int64)
    reach_l, reach_w = half_l + margin, half_w + margin
    face_d = np.zeros((n_l + 1, n_w + 1), np.int64)
    grown_d = np.zeros((n_l + 1, n_w + 1), np.int64)
    for y in range(n_yaws):
        face_d[:] = 0
        grown_d[:] = 0
        for p in range(n_points):
            cu, cv = coord_u[y, p], coord_v[y, p]
            iu0, iu1, su0, su1, tu0, tu1 = _skin(cu, offs_l, lo_l, hi_l, sensor_u[y], half_l, skin)
            iv0, iv1, sv0, sv1, tv0, tv1 = _skin(cv, offs_w, lo_w, hi_w, sensor_v[y], half_w, skin)
            # on u's skin, inside along v
            _add(face_d, su0, su1, iv0, iv1)
            _add(face_d, tu0, tu1, iv0, iv1)
            # inside along u off its skin (the inside run less the skin runs, which lie in it in
            # order), on v's skin
            cur = iu0
            if su0 < su1:
                _add(face_d, cur, su0, sv0, sv1)
                _add(face_d, cur, su0, tv0, tv1)
                cur = su1
            if tu0 < tu1:
                _add(face_d, cur, tu0, sv0, sv1)
                _add(face_d, cur, tu0, tv0, tv1)
                cur = tu1
            _add(face_d, cur, iu1, sv0, sv1)
            _add(face_d, cur, iu1, tv0, tv1)
            n0, n1 = _span(cu, offs_l, 0, n_l, reach_l)
            m0, m1 = _span(cv, offs_w, 0, n_w, reach_w)
            _add(grown_d, n0, n1, m0, m1)
        for target, out in ((face_d, face_points), (grown_d, grown)):
            for i in range(n_l):
                acc = 0
                for j in range(n_w):
                    acc += target[i, j]
                    out[y, i, j] = acc + (out[y, i - 1, j] if i > 0 else 0)
    return face_points, grown
