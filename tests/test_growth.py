"""The compiled cell grid and cluster growth (latte.oneclick.growth) against the definitions they
implement: scipy's KD-tree ball query, and DBSCAN grown wave by wave from a core cell."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from latte.frame import prepare_frame
from latte.oneclick.growth import GROWN, TOO_MANY_POINTS, TOO_WIDE, CellGrid
from latte.synthetic import make_scene


@pytest.fixture(scope="module")
def cells():
    """A synthetic street's voxels (cars, people, walls, trees) with their growth radii."""
    index = prepare_frame(make_scene(3).points).index
    return index.voxels, index.voxel_radius, index.config


def _reference_grow(centroid, count, radius, start, min_samples, max_points, max_extent):
    """DBSCAN from a core cell with a KD-tree, the growth before it was compiled."""
    tree = cKDTree(centroid)
    member = np.zeros(len(centroid), dtype=bool)
    member[start] = True
    frontier, total = [start], int(count[start])
    lo = hi = centroid[start, :2]
    while frontier:
        reached: set[int] = set()
        for c in frontier:
            neighbours = tree.query_ball_point(centroid[c], radius[c])
            if count[neighbours].sum() >= min_samples:
                reached.update(n for n in neighbours if not member[n])
        if not reached:
            break
        frontier = sorted(reached)
        member[frontier] = True
        total += int(count[frontier].sum())
        if total > max_points:
            return member, TOO_MANY_POINTS
        lo = np.minimum(lo, centroid[frontier, :2].min(axis=0))
        hi = np.maximum(hi, centroid[frontier, :2].max(axis=0))
        if (hi - lo).max() > max_extent:
            return member, TOO_WIDE
    return member, GROWN


def test_ball_queries_find_what_a_kd_tree_finds(cells):
    vox, _, _ = cells
    tree = cKDTree(vox.centroid)
    rng = np.random.default_rng(0)
    for k in rng.choice(len(vox.count), 200, replace=False):
        # around a cell and off it, at a near cell's radius and at a far one's
        for centre in (vox.centroid[k], vox.centroid[k] + rng.normal(0, 0.3, 3)):
            for radius in (0.16, 0.9, 2.5):
                expected = np.sort(np.asarray(tree.query_ball_point(centre, radius), dtype=np.int64))
                assert np.array_equal(vox.grid.within(centre, radius), expected)
    assert len(vox.grid.within(vox.centroid.max(axis=0) + 10.0, 1.0)) == 0  # outside the grid: nothing


@pytest.mark.parametrize("min_samples", [None, 40])  # the config's, and one that leaves many cells border cells
def test_core_cells_and_grown_clusters_are_dbscan_s(cells, min_samples):
    vox, radius, config = cells
    min_samples = min_samples or config.min_samples
    tree = cKDTree(vox.centroid)
    rng = np.random.default_rng(1)
    sample = rng.choice(len(vox.count), 300, replace=False)
    expected = np.array([vox.count[tree.query_ball_point(vox.centroid[c], radius[c])].sum() >= min_samples
                         for c in sample])
    core = vox.grid.core(sample, vox.count, radius, min_samples)
    assert np.array_equal(core, expected) and core.any()
    ended = set()
    for start in sample[core][:20]:
        for max_points, max_extent in ((config.max_points, config.max_extent), (300, config.max_extent), (10**6, 3.0)):
            member, how = vox.grid.grow(int(start), vox.count, radius, min_samples, max_points, max_extent)
            ref_member, ref_how = _reference_grow(vox.centroid, vox.count, radius, int(start), min_samples,
                                                  max_points, max_extent)
            assert how == ref_how
            assert np.array_equal(member, ref_member)
            ended.add(how)
    assert ended == {GROWN, TOO_MANY_POINTS, TOO_WIDE}  # every ending was compared
    if min_samples == 40:
        assert not core.all()  # border cells were among those compared


def test_an_empty_grid_finds_nothing():
    grid = CellGrid.build(np.zeros((0, 3)))
    assert len(grid.within(np.zeros(3), 5.0)) == 0
    assert len(grid.core(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0), 4)) == 0


def test_a_cloud_kilometres_across_gets_bigger_buckets_and_the_same_answers():
    rng = np.random.default_rng(2)
    xyz = np.vstack([rng.uniform(-20, 20, (3000, 3)) * (1, 1, 0.1), [[4000.0, -3500.0, 0.0]]])  # a stray point
    grid = CellGrid.build(xyz)
    assert grid.size > 0.5 and len(grid.columns) <= (1 << 22) + 1  # not a table of 8000 x 7000 columns
    tree = cKDTree(xyz)
    for k in rng.choice(len(xyz), 100, replace=False):
        assert np.array_equal(grid.within(xyz[k], 1.5), np.sort(np.asarray(tree.query_ball_point(xyz[k], 1.5))))
    assert np.array_equal(grid.within(xyz[-1], 1.0), [len(xyz) - 1])


def test_warming_up_compiles_every_kernel():
    from latte.oneclick import growth

    growth.warm_up()  # what latte serve runs at start
    assert growth._core.signatures and growth._grow.signatures
