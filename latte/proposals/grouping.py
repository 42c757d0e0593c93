"""The frame's object points grouped into objects: connected cells of a bird's-eye grid, with the
pieces a far object falls into joined."""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from latte.proposals.config import ProposalConfig


def joined(xy: np.ndarray, groups: np.ndarray, config: ProposalConfig) -> np.ndarray:
    """``groups`` (N,) of (N, 2) positions with far pieces of one object joined (see
    ``ProposalConfig.join_from``), renumbered 0..G-1."""
    if len(groups) == 0:
        return groups
    count = int(groups.max()) + 1
    by_group = np.argsort(groups, kind="stable")
    bounds = np.searchsorted(groups[by_group], np.arange(count + 1))
    ordered = xy[by_group]
    lo, hi = np.minimum.reduceat(ordered, bounds[:-1]), np.maximum.reduceat(ordered, bounds[:-1])
    small = np.hypot(*(hi - lo).T) <= float(np.hypot(*config.join_size))
    far = np.hypot(xy[:, 0], xy[:, 1]) >= config.join_from
    candidates = np.flatnonzero(far & small[groups])
    if len(candidates) < 2:
        return groups
    # The beams spread in elevation, not in azimuth: the gaps they leave run along the line of sight
    # (a sloping surface's beams land deeper one after another); across it a scan line is dense.
    # In log range and azimuth (which wraps round behind the sensor), scaled so that the near pairs'
    # steps are at most 1 in both (a gap along the line of sight grows with the range; a cell across
    # it is the widest angle at join_from), a superset of them is found at once (a hair over 1 for
    # rounding), then measured as they are.
    cxy = xy[candidates]
    per_step = math.asin(config.cell / config.join_from)
    turn = 2 * math.pi / per_step
    warped = np.column_stack([np.log(np.hypot(cxy[:, 0], cxy[:, 1])) / -math.log1p(-config.join_per_metre),
                              np.arctan2(cxy[:, 1], cxy[:, 0]) % (2 * math.pi) / per_step])
    warped[:, 1] %= turn  # an azimuth a hair under 2 pi scales to the turn itself
    pairs = cKDTree(warped, boxsize=[0.0, turn]).query_pairs(1.01, p=np.inf, output_type="ndarray")
    a, b = candidates[pairs[:, 0]], candidates[pairs[:, 1]]
    apart = groups[a] != groups[b]
    a, b = a[apart], b[apart]
    r = np.hypot(xy[a, 0], xy[a, 1])
    sight = xy[a] / r[:, None]
    d = xy[b] - xy[a]
    deep = np.abs(np.sum(d * sight, axis=1))
    side = np.abs(d[:, 0] * sight[:, 1] - d[:, 1] * sight[:, 0])
    near = (deep <= config.join_per_metre * r) & (side <= config.cell)
    if not near.any():
        return groups
    # Each pair of pieces once, at its nearest points' gap.
    ga, gb = np.minimum(groups[a[near]], groups[b[near]]), np.maximum(groups[a[near]], groups[b[near]])
    gap = np.hypot(deep[near], side[near])
    order = np.lexsort((gap, gb, ga))
    key = ga[order] * count + gb[order]
    first = order[np.r_[True, key[1:] != key[:-1]]]
    # The nearest pieces first
    links = sorted(zip(gap[first].tolist(), ga[first].tolist(), gb[first].tolist(), strict=True))
    members: dict[int, np.ndarray] = {}

    def points(g: int) -> np.ndarray:
        if g not in members:
            members[g] = xy[by_group[bounds[g]:bounds[g + 1]]]
        return members[g]

    parent = np.arange(count)

    def root(g: int) -> int:
        while parent[g] != g:
            parent[g] = parent[parent[g]]
            g = parent[g]
        return g

    for _, g1, g2 in links:
        r1, r2 = root(g1), root(g2)
        if r1 == r2:
            continue
        both = np.concatenate([points(r1), points(r2)])
        if fits_footprint(both, config.join_size):
            parent[r2] = r1
            members[r1] = both
    roots = np.array([root(g) for g in range(count)])
    return np.unique(roots, return_inverse=True)[1][groups]


def fits_footprint(xy: np.ndarray, size: tuple[float, float], headings: int = 12) -> bool:
    """Whether (N, 2) positions fit a rectangle of ``size`` (length, width) at one of ``headings``
    orientations."""
    for theta in np.arange(headings) * (np.pi / headings):
        c, s = math.cos(theta), math.sin(theta)
        along, across = np.ptp(xy @ np.array([c, s])), np.ptp(xy @ np.array([-s, c]))
        if along <= size[0] and across <= size[1]:
            return True
    return False


def grid_groups(xy: np.ndarray, cell: float) -> np.ndarray:
    """The connected group (8-neighbour occupied cells of size ``cell``) of each (N, 2) position."""
    if len(xy) == 0:
        return np.zeros(0, dtype=np.int64)
    cells = np.floor(xy / cell).astype(np.int64)
    cells -= cells.min(axis=0)
    grid = np.zeros(cells.max(axis=0) + 1, dtype=bool)
    grid[cells[:, 0], cells[:, 1]] = True
    labels, _ = ndimage.label(grid, structure=np.ones((3, 3), dtype=bool))
    return labels[cells[:, 0], cells[:, 1]].astype(np.int64) - 1
