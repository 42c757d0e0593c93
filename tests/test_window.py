"""The compiled footprint counts of the merge and sparse-view repair (latte.oneclick.window) against
their definition: every footprint's face points and banded points, counted point by point."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import latte.oneclick.window as window
from latte.oneclick.config import OneClickConfig


def _defined_counts(xyz, seed, size, config, sensor):
    """Face points and points within the band of each footprint (Y, L, W), from boolean arrays."""
    yaws = np.arange(config.window_yaws) * (np.pi / config.window_yaws)
    half = np.asarray(size) / 2
    offs = [np.arange(-half[0], half[0] + 1e-9, config.window_step), np.arange(-half[1], half[1] + 1e-9,
                                                                               config.window_step)]
    rel = (xyz[:, :2] - seed[:2])[:: max(1, len(xyz) // config.window_points)]
    c, s = np.cos(yaws), np.sin(yaws)
    flags = []
    for k, axis in enumerate((np.stack([c, s], axis=1), np.stack([-s, c], axis=1))):
        coord, at = axis @ rel.T, axis @ (np.asarray(sensor) - seed[:2])
        d = np.abs(coord[:, None, :] - offs[k][None, :, None])
        lo, hi = offs[k][None, :] - half[k], offs[k][None, :] + half[k]
        face = np.where(at[:, None] < lo, lo, np.where(at[:, None] > hi, hi, np.nan))
        inside = d <= half[k]
        flags.append((inside, inside & (np.abs(coord[:, None, :] - face[:, :, None]) <= config.window_skin),
                      d <= half[k] + config.window_margin))
    (in_u, skin_u, near_u), (in_v, skin_v, near_v) = (tuple(f.astype(np.int64) for f in x) for x in flags)
    face_points = np.einsum("yin,yjn->yij", skin_u, in_v) + np.einsum("yin,yjn->yij", in_u - skin_u, skin_v)
    return face_points, np.einsum("yin,yjn->yij", near_u, near_v)


@pytest.mark.parametrize("sensor", [(0.0, 0.0), (3.0, 1.0), (8.0, 8.0)])  # far, level with some windows, inside
def test_footprint_counts_are_those_counted_point_by_point(monkeypatch, sensor):
    rng = np.random.default_rng(0)
    config = replace(OneClickConfig(), window_points=400)
    seen = []
    counts = window._counts
    monkeypatch.setattr(window, "_counts", lambda *a: seen.append(counts(*a)) or seen[-1])
    for trial in range(12):
        seed = np.array([rng.uniform(4, 12), rng.uniform(-3, 9), 0.0])
        # a car's L of faces, clutter around it, and points exactly on footprint edges (a 0.1 m grid)
        face = np.c_[rng.uniform(-2, 2, 150), np.full(150, -0.8)] + seed[:2]
        clutter = seed[:2] + rng.uniform(-4, 4, (150, 2))
        grid = seed[:2] + np.round(rng.uniform(-3, 3, (100, 2)), 1)
        xyz = np.c_[np.vstack([face, clutter, grid]), np.zeros(400)]
        size = [(3.9, 1.6), (5.1, 1.9), (0.8, 0.6)][trial % 3]
        mask = window.best_window(xyz, seed, size, config, sensor=sensor)
        expected = _defined_counts(xyz, seed, size, config, sensor)
        assert np.array_equal(seen[-1][0], expected[0]) and np.array_equal(seen[-1][1], expected[1])
        assert mask.any()  # the footprints hold the seed's surroundings


def test_warming_up_compiles_the_kernel_the_page_s_clicks_use():
    window.warm_up()  # what latte serve runs at start
    assert window._counts.signatures
