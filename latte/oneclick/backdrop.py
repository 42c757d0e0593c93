"""A backdrop behind the clicked object: a fence, a wall or a hedge its cluster merged with.

A LiDAR sees an object's faces turned towards it, so the rest of the object's points lie
on the far side of each face it shows.  A straight run of points with the rest of the
cluster between it and the sensor, running past the rest at an end and apart from it by
a strip of free space, is no face of the object: it is something behind it (a fence
0.5 m beyond a parked car's far side, whose points join the car's and turn its box).
Such a run, and whatever lies beyond it, is not the object.  The free strip tells it from
the chord of an object's own L (the far ends of its two faces, with the rest of it on the
sensor's side too): the faces run on into the chord, nothing runs on into a backdrop.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from latte.oneclick.config import OneClickConfig


def backdrop_line(xy: np.ndarray, seed: np.ndarray, config: OneClickConfig,
                  sensor: tuple[float, float] = (0.0, 0.0)) -> tuple[np.ndarray, float] | None:
    """The backdrop of a cluster's (N, 2) bird's-eye points, or None: ``(normal (2,), cut)``, the
    line's unit normal pointing away from the sensor and where the free strip in front of it is
    cut, so that the points ``p`` with ``p @ normal >= cut`` are the backdrop's or beyond it.

    The line is searched over ``backdrop_angles`` headings on at most ``yaw_points`` of the points
    (evenly strided; every share and count below is the sample's):
    the densest run ``backdrop_tolerance`` m either side of a line with at most
    ``1 - backdrop_rest_share`` of the other points beyond it.  It is a backdrop where it holds
    ``backdrop_min_share`` of the points (and ``backdrop_min_points``), the rest hold
    ``backdrop_min_rest``, its least-squares line keeps that share of the rest on the sensor's
    side, it runs ``backdrop_overhang`` m past the rest at one end at least, a strip
    ``backdrop_free`` m wide in front of it, starting at most ``backdrop_reach`` m from it, holds
    none of the rest (the cut runs along its middle), and the ``seed`` (2,) (the click) is in
    front of the cut.
    """
    c = config
    if len(xy) < c.backdrop_min_points + c.backdrop_min_rest:
        return None
    # Every count is on an evenly strided sample: the least a run holds scales with it.
    rel = np.ascontiguousarray(xy[:: max(1, -(-len(xy) // c.yaw_points))] - np.asarray(sensor), dtype=np.float64)
    least = max(c.backdrop_min_points * len(rel) / len(xy), c.backdrop_min_share * len(rel))
    theta = np.arange(c.backdrop_angles) * (math.pi / c.backdrop_angles)
    counts, far = _densest_far_runs(rel, theta, float(c.backdrop_tolerance), float(1.0 - c.backdrop_rest_share))
    seed_rel = np.asarray(seed, dtype=np.float64) - np.asarray(sensor)
    for a in np.argsort(-counts, kind="stable")[:c.backdrop_tries]:
        if counts[a] < least:
            break
        on = np.abs(rel @ np.array([-math.sin(theta[a]), math.cos(theta[a])]) - far[a]) <= c.backdrop_tolerance
        if np.count_nonzero(on) < 2:
            continue
        normal, offset = _refit(rel[on])
        if offset < 0:  # the normal points away from the sensor (at the origin here)
            normal, offset = -normal, -offset
        q = rel @ normal
        on = np.abs(q - offset) <= c.backdrop_tolerance
        rest = ~on
        if np.count_nonzero(on) < least or np.count_nonzero(rest) < c.backdrop_min_rest * len(rel) / len(xy):
            continue
        if np.mean(q[rest] < offset) < c.backdrop_rest_share:
            continue  # the rest is not all on the sensor's side: a face of the object, not behind it
        along = np.array([-normal[1], normal[0]])
        a_on, a_rest = rel[on] @ along, rel[rest] @ along
        overhang = max(float(a_rest.min() - a_on.min()), float(a_on.max() - a_rest.max()))
        if overhang < c.backdrop_overhang:
            continue  # within the object's span: a roof's far edge, a bonnet's
        strip = _free_strip(offset - q[q < offset - c.backdrop_tolerance], c)
        if strip is None:
            continue  # the rest runs on into the line: the chord of the object's own faces
        cut = offset - strip
        if seed_rel @ normal >= cut:
            return None  # the click is on the backdrop itself: it is the object asked for
        return normal, float(cut + np.asarray(sensor) @ normal)
    return None


def before_backdrop(xy: np.ndarray, seed: np.ndarray, config: OneClickConfig,
                    least: int) -> tuple[np.ndarray, tuple[np.ndarray, float]] | None:
    """Which of (N, 2) bird's-eye points lie in front of their backdrop (:func:`backdrop_line`, seen
    from ``seed`` (2,)): ``(mask (N,), (normal, cut))``, or None where they hold none or fewer than
    ``least`` of them lie in front of it."""
    line = backdrop_line(xy, seed, config)
    if line is None:
        return None
    front = xy @ line[0] < line[1]
    return (front, line) if np.count_nonzero(front) >= least else None


def _free_strip(ahead: np.ndarray, config: OneClickConfig) -> float | None:
    """The middle (m in front of the line) of the nearest strip ``backdrop_free`` wide, starting
    ``backdrop_tolerance`` to ``backdrop_reach`` m in front of the line, that holds none of the
    points ``ahead`` (m in front of it); None where there is none."""
    if len(ahead) == 0:
        return None
    ends = np.sort(ahead)
    starts = np.concatenate([[config.backdrop_tolerance], ends[:-1]])
    free = np.flatnonzero((ends - starts >= config.backdrop_free) & (starts <= config.backdrop_reach))
    if len(free) == 0:
        return None
    return float((starts[free[0]] + ends[free[0]]) / 2)


def _refit(xy: np.ndarray) -> tuple[np.ndarray, float]:
    """The least-squares line of (M >= 2, 2) points: its unit normal and offset."""
    centre = xy.mean(axis=0)
    _, vectors = np.linalg.eigh(np.cov((xy - centre).T))
    direction = vectors[:, 1]
    normal = np.array([-direction[1], direction[0]])
    return normal, float(centre @ normal)


@numba.njit(cache=True, nogil=True)
def _densest_far_runs(xy, theta, tolerance, beyond_share):  # pragma: no cover - compiled
    """For each heading of (A,) ``theta``: about the most (N, 2) points (sensor at the origin) within
    ``tolerance`` of one line of that heading that has at most ``beyond_share`` of the other points
    farther from the sensor than it, and the line's offset along the heading's normal (signed:
    its sign is the side of the sensor the line is on).  The offsets are binned a quarter of the
    run's width apart (the least-squares fit that follows places the line)."""
    n = len(xy)
    counts = np.zeros(len(theta), np.int64)
    far = np.zeros(len(theta))
    q = np.empty(n)
    step = tolerance / 2
    for a in range(len(theta)):
        nx, ny = -math.sin(theta[a]), math.cos(theta[a])
        total = 0.0
        for i in range(n):
            q[i] = xy[i, 0] * nx + xy[i, 1] * ny
            total += q[i]
        sign = 1.0 if total >= 0 else -1.0
        low, high = np.inf, -np.inf
        for i in range(n):
            q[i] *= sign  # farther from the sensor is higher
            low, high = min(low, q[i]), max(high, q[i])
        bins = np.zeros(int((high - low) / step) + 1, np.int64)
        for i in range(n):
            bins[int((q[i] - low) / step)] += 1
        beyond = 0
        for b in range(len(bins) - 1, -1, -1):  # the run's far bin, from the farthest
            if beyond > beyond_share * n:
                break
            count = 0
            for k in range(max(0, b - 3), b + 1):  # four bins: the run's width
                count += bins[k]
            if beyond <= beyond_share * (n - count) and count > counts[a]:
                counts[a] = count
                far[a] = sign * (low + (b - 1) * step)
            beyond += bins[b]
    return counts, far


def warm_up() -> None:
    """Compile (or load from numba's cache) the line search on a handful of points."""
    _densest_far_runs(np.array([[10.0, 0.0], [10.5, 0.2], [11.0, -0.3]]), np.array([0.0, 1.0]), 0.1, 0.1)
