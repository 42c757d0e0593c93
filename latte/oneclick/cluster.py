"""Cluster growth with DBSCAN semantics, from the clicked point only.

A point is a core point when at least ``min_samples`` non-ground points (itself
included) lie within ``eps`` of it; the cluster grows outward from the seed through
core points only, picking up the border points they reach.  ``eps`` widens with range
because the beams spread (HDL-64E rings are ~0.4 degrees apart).
"""

from __future__ import annotations

import numpy as np

from latte.oneclick.config import NoObjectError, OneClickConfig
from latte.oneclick.index import FrameIndex


def _core_mask(index: FrameIndex, positions: np.ndarray, radius: np.ndarray, config: OneClickConfig) -> np.ndarray:
    counts = index.object_tree.query_ball_point(index.tree_xyz(positions), radius[positions], return_length=True)
    return np.asarray(counts) >= config.min_samples


def _grow(index: FrameIndex, start: int, radius: np.ndarray, config: OneClickConfig) -> np.ndarray:
    """Return the boolean membership (M,) of the DBSCAN cluster grown from core point ``start``."""
    xyz, tree = index.object_xyz, index.object_tree
    in_cluster = np.zeros(len(xyz), dtype=bool)
    in_cluster[start] = True
    frontier = np.array([start])
    reached = np.zeros(len(xyz), dtype=bool)
    lo, hi = xyz[start, :2].copy(), xyz[start, :2].copy()
    total = 1
    while len(frontier):
        neighbours = tree.query_ball_point(index.tree_xyz(frontier), radius[frontier], return_sorted=False)
        core = [n for n in neighbours if len(n) >= config.min_samples]
        if not core:
            break
        reached[np.concatenate(core)] = True  # marking beats np.unique on long neighbour lists
        reached &= ~in_cluster
        frontier = np.flatnonzero(reached)
        reached[frontier] = False
        in_cluster[frontier] = True
        total += len(frontier)
        if total > config.max_points:
            raise NoObjectError(
                f"the cluster has more than {config.max_points} points: a building or vegetation, not an object",
                oversized=True,
            )
        if len(frontier):
            lo = np.minimum(lo, xyz[frontier, :2].min(axis=0))
            hi = np.maximum(hi, xyz[frontier, :2].max(axis=0))
            if (hi - lo).max() > config.max_extent:
                # Stop early: growing a whole building or hedge row costs seconds.
                raise NoObjectError(
                    f"the cluster spans more than {config.max_extent:.0f} m: a building or vegetation, not an object",
                    oversized=True,
                )
    return in_cluster


def grow_cluster(index: FrameIndex, seed: int, config: OneClickConfig) -> np.ndarray:
    """Return the object-array positions (K,) of the seed's cluster, DBSCAN semantics.

    ``seed`` is a position in ``index.object_xyz``.  A seed that is not itself a
    core point, or whose cluster is too small to be an object (a wheel, a mirror),
    starts over from the nearest core point within ``snap_radius`` outside what
    was tried: a click lands on such stray parts as often as on the surface.
    Raises :class:`NoObjectError` when no object is found that near.
    """
    xyz = index.object_xyz
    radius = np.maximum(config.eps, config.eps_per_metre * index.object_range)
    near = index.near(xyz[seed], config.snap_radius)
    cores = near[_core_mask(index, near, radius, config)] if len(near) else near
    cores = cores[np.argsort(np.linalg.norm(xyz[cores] - xyz[seed], axis=1))]
    if len(cores) == 0:
        raise NoObjectError(
            f"only {len(near)} point(s) within {config.snap_radius} m of the click and none has "
            f"{config.min_samples} neighbours within {radius[seed]:.2f} m: no object there"
        )
    if _core_mask(index, np.array([seed]), radius, config)[0]:
        cores = np.concatenate([[seed], cores[cores != seed]])
    tried = np.zeros(len(xyz), dtype=bool)
    best = np.array([seed])
    for start in cores[: config.max_restarts + 1]:
        if tried[start]:
            continue
        members = _grow(index, int(start), radius, config)
        if np.count_nonzero(members) >= config.min_points:
            members[seed] = True
            return np.flatnonzero(members)
        tried |= members
        if np.count_nonzero(members) > len(best):
            best = np.flatnonzero(members)
    return best
