"""Cluster growth with DBSCAN semantics, from the clicked point only.

A point is a core point when at least ``min_samples`` non-ground points (itself
included) lie within ``eps`` of it; the cluster grows outward from the seed through
core points only, picking up the border points they reach.  ``eps`` widens with range
because the beams spread (HDL-64E rings are ~0.4 degrees apart).

The growth walks the index's voxels (``config.voxel`` cells, each standing at its
points' centroid and counting them all) rather than single points: near the sensor a
wall or a truck holds ten thousand points in a tenth as many cells, so finding (and
refusing) a building costs milliseconds.  Far away, where it matters for DBSCAN's
neighbour counts, a cell holds one point or two and the growth is the points' own.  The
neighbour search and the growth run compiled (:mod:`latte.oneclick.growth`).
"""

from __future__ import annotations

import numpy as np

from latte.oneclick.config import NoObjectError, OneClickConfig
from latte.oneclick.growth import TOO_MANY_POINTS, TOO_WIDE
from latte.oneclick.index import FrameIndex, Voxels, neighbourhood_radius


def _grow(vox: Voxels, start: int, radius: np.ndarray, config: OneClickConfig) -> np.ndarray:
    """Return the boolean cell membership of the DBSCAN cluster grown from core cell ``start``."""
    member, ended = vox.grid.grow(start, vox.count, radius, config.min_samples, config.max_points,
                                  config.max_extent)
    if ended == TOO_MANY_POINTS:
        raise NoObjectError(
            f"the cluster has more than {config.max_points} points: a building or vegetation, not an object",
            oversized=True,
        )
    if ended == TOO_WIDE:
        # Stopped early: growing a whole building or hedge row is wasted work.
        raise NoObjectError(
            f"the cluster spans more than {config.max_extent:.0f} m: a building or vegetation, not an object",
            oversized=True,
        )
    return member


def smaller_than_any_object(xyz: np.ndarray, config: OneClickConfig) -> tuple[float, float] | None:
    """``(span, height)`` of (K, 3) cluster points narrower than ``min_object_side`` and lower than
    ``min_object_height`` (a mirror, a wheel, a stray point's neighbours), else None."""
    span, height = float(np.ptp(xyz[:, :2], axis=0).max()), float(np.ptp(xyz[:, 2]))
    return (span, height) if span < config.min_object_side and height < config.min_object_height else None


def _cores_nearest_first(vox: Voxels, cells: np.ndarray, radius: np.ndarray, config: OneClickConfig,
                         chunk: int = 32):
    """The core cells among ``cells`` (nearest the click first), tested a few at a time: beside a
    wall a snap radius holds thousands of cells and the first core is usually among the first few."""
    for k in range(0, len(cells), chunk):
        part = cells[k:k + chunk]
        yield from part[vox.grid.core(part, vox.count, radius, config.min_samples)].tolist()


def grow_cluster(index: FrameIndex, seed: int, config: OneClickConfig) -> np.ndarray:
    """Return the object-array positions (K,) of the seed's cluster, DBSCAN semantics.

    ``seed`` is a position in ``index.object_xyz``.  A seed that is not itself a
    core point, or whose cluster is too small to be an object (fewer than ``min_points``, or
    smaller than ``min_object_side`` across and ``min_object_height`` high: a wheel, a mirror),
    starts over from the nearest core point within ``snap_radius`` outside what
    was tried: a click lands on such stray parts as often as on the surface.
    Raises :class:`NoObjectError` when no object is found that near.
    """
    vox = index.voxels
    radius = index.voxel_radius if config is index.config else neighbourhood_radius(vox, config)
    home = int(vox.of[seed])
    near = vox.grid.within(vox.centroid[home], config.snap_radius)
    near = near[np.argsort(np.linalg.norm(vox.centroid[near] - vox.centroid[home], axis=1), kind="stable")]
    near = np.concatenate([[home], near[near != home]])
    tried = np.zeros(len(vox.count), dtype=bool)
    best = np.array([seed])
    restarts = 0
    found = False
    for start in _cores_nearest_first(vox, near, radius, config):
        found = True
        if tried[start]:
            continue  # a core of a cluster already tried: not a restart of its own
        if restarts > config.max_restarts:
            break
        restarts += 1
        cells = _grow(vox, int(start), radius, config)
        members = cells[vox.of]
        if np.count_nonzero(members) >= config.min_points \
                and smaller_than_any_object(index.object_xyz[members], config) is None:
            members[seed] = True
            return np.flatnonzero(members)
        tried |= cells
        if np.count_nonzero(members) > len(best):
            best = np.flatnonzero(members)
    if not found:
        points = int(vox.count[near].sum())
        raise NoObjectError(
            f"only {points} point(s) within {config.snap_radius} m of the click and none has "
            f"{config.min_samples} neighbours within {radius[home]:.2f} m: no object there"
        )
    return best
