"""The compiled point queries against the definitions they replace: ``Box3D.contains`` point by
point, the numpy heading search of the L-shape fit, and the numpy see-through ray count."""

import math

import numpy as np
import pytest

from latte.geometry import Box3D, within
from latte.oneclick import boxquery, lshape
from latte.oneclick.boxquery import SortedPoints, outside


def _random_box(rng) -> Box3D:
    return Box3D(tuple(rng.uniform(-20, 20, 3) * [1, 1, 0.1]), tuple(rng.uniform(0.2, 9.0, 3)), rng.uniform(-4, 4))


def test_points_in_a_box_are_those_the_box_contains():
    rng = np.random.default_rng(3)
    xyz = rng.uniform(-25, 25, (20000, 3)) * [1, 1, 0.1]
    box = Box3D((1.0, 2.0, 0.0), (4.0, 2.0, 1.5), 0.5)
    # Points on a face, an edge and a corner of the box (in its axes), which the queries below ask for.
    faces = np.array([[2.0, 0.3, 0.1], [-2.0, -1.0, 0.75], [1.0, 1.0, -0.75]]) @ box.rotation().T + box.center
    xyz = np.vstack([xyz, faces])
    query = SortedPoints(xyz)
    for k in range(300):
        probe = box if k == 0 else _random_box(rng)
        margin = float(rng.choice([0.0, 0.1, 0.5])) if k else 0.0
        assert np.array_equal(query.in_box(probe, margin), np.flatnonzero(probe.contains(xyz, margin)))
    assert set(range(20000, 20003)) <= set(query.in_box(box, 1e-9))


def test_points_outside_boxes_are_those_no_box_contains():
    rng = np.random.default_rng(4)
    xyz = rng.uniform(-10, 10, (5000, 3))
    for n in (0, 1, 3, 6):
        boxes = [_random_box(rng) for _ in range(n)]
        expected = np.ones(len(xyz), dtype=bool)
        for box in boxes:
            expected &= ~box.contains(xyz)
        assert np.array_equal(outside(xyz, boxes), expected)
    assert outside(np.zeros((0, 3)), [_random_box(rng)]).shape == (0,)


def test_no_points_no_members():
    box = Box3D((0.0, 0.0, 0.0), (1.0, 1.0, 1.0), 0.0)
    assert SortedPoints(np.zeros((0, 3))).in_box(box).shape == (0,)
    far = SortedPoints(np.array([[50.0, 0.0, 0.0]]))
    assert far.in_box(box).shape == (0,)


def test_within_is_all_along_each_axis():
    rng = np.random.default_rng(5)
    local = rng.normal(0, 1, (1000, 3))
    half = np.array([0.5, 1.0, 2.0])
    assert np.array_equal(within(local, half), np.all(np.abs(local) <= half, axis=1))
    assert np.array_equal(within(local[:, :2], 0.7), np.all(np.abs(local[:, :2]) <= 0.7, axis=1))


def _reference_yaws(xy, theta, sensor, floor):
    """The heading search as numpy arrays: every angle's distances to the faces turned to the sensor."""
    e1 = np.stack([np.cos(theta), np.sin(theta)])
    e2 = np.stack([-np.sin(theta), np.cos(theta)])
    out = []
    for e in (e1, e2):
        c = (xy @ e).T
        s = np.asarray(sensor) @ e
        lo, hi = c.min(axis=1), c.max(axis=1)
        face = np.where(np.abs(lo - s) <= np.abs(hi - s), lo, hi)
        out.append(np.abs(c - face[:, None]))
    d1, d2 = out
    close = (1.0 / np.maximum(np.minimum(d1, d2), floor)).sum(axis=1)
    on1 = d1 <= d2
    cost = np.zeros(len(theta))
    for d, mask in ((d1, on1), (d2, ~on1)):
        n = mask.sum(axis=1)
        mean = (d * mask).sum(axis=1) / np.maximum(n, 1)
        cost += np.where(n > 0, (d * d * mask).sum(axis=1) / np.maximum(n, 1) - mean**2, 0.0)
    return close, cost


@pytest.mark.parametrize("sensor", [(0.0, 0.0), (12.0, 3.0)])
def test_the_compiled_heading_search_scores_as_the_array_definition(sensor):
    rng = np.random.default_rng(6)
    theta = np.arange(90) * (np.pi / 180)
    for _ in range(40):
        yaw, n = rng.uniform(0, math.pi), int(rng.integers(3, 600))
        along = rng.uniform(-2.0, 2.0, n)
        side = rng.random(n) < 0.5  # an L: points on two faces
        local = np.column_stack([np.where(side, along, 2.0), np.where(side, -0.9, along * 0.45)])
        local += rng.normal(0, 0.03, local.shape)
        xy = local @ np.array([[math.cos(yaw), math.sin(yaw)], [-math.sin(yaw), math.cos(yaw)]])
        xy += rng.uniform(-30, 30, 2)
        close, cost = lshape._yaw_scores(xy, theta, *sensor, 0.1)
        ref_close, ref_cost = _reference_yaws(xy, theta, sensor, 0.1)
        np.testing.assert_allclose(close, ref_close, rtol=1e-9)
        np.testing.assert_allclose(cost, ref_cost, rtol=1e-7, atol=1e-12)


def _reference_rays(index, axes, lo, hi, z_lo, z_hi, margin, most=400):
    """The see-through count as arrays (what ``FrameIndex.rays_at`` computed before it was compiled)."""
    corners = np.array([[lo[0], lo[1]], [lo[0], hi[1]], [hi[0], lo[1]], [hi[0], hi[1]]]) @ axes
    reach = np.hypot(corners[:, 0], corners[:, 1])
    angles = np.arctan2(corners[:, 1], corners[:, 0])
    mid = float(angles[0])
    rel = (angles - mid + np.pi) % (2 * np.pi) - np.pi
    if reach.min() < 1e-9 or np.ptp(rel) >= np.pi:
        return 0, 0, 0
    r_min, r_max = float(reach.min()), float(reach.max())
    pts = index.in_directions(mid + float(rel.min()), mid + float(rel.max()),
                              min(math.atan2(z_lo, r_min), math.atan2(z_lo, r_max)),
                              max(math.atan2(z_hi, r_min), math.atan2(z_hi, r_max)))
    if len(pts) == 0:
        return 0, 0, 0
    pts = pts[:: max(1, -(-len(pts) // most))]
    d = np.column_stack([pts[:, :2] @ axes.T, pts[:, 2]])
    low, high = np.array([lo[0], lo[1], z_lo]), np.array([hi[0], hi[1], z_hi])
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = low / d, high / d
    finite = np.isfinite(t1) & np.isfinite(t2)
    t_in = np.max(np.where(finite, np.minimum(t1, t2), -np.inf), axis=1)
    t_out = np.min(np.where(finite, np.maximum(t1, t2), np.inf), axis=1)
    crosses = ~np.any(~finite & ((low > 0) | (high < 0)), axis=1) & (t_in <= t_out) & (t_in > 0)
    length = np.linalg.norm(d, axis=1)
    through = crosses & ((1.0 - t_out) * length >= margin)
    hidden = crosses & ((t_in - 1.0) * length >= margin)
    return int(through.sum()), int(hidden.sum()), int(crosses.sum() - through.sum() - hidden.sum())


def test_the_compiled_ray_count_is_the_array_definition():
    from latte.frame import prepare_frame
    from latte.synthetic import make_scene

    index = prepare_frame(make_scene(2).points).index
    rng = np.random.default_rng(6)
    seen = set()
    for _ in range(400):
        theta = rng.uniform(-np.pi, np.pi)
        axes = np.array([[math.cos(theta), math.sin(theta)], [-math.sin(theta), math.cos(theta)]])
        lo = rng.uniform(-25, 25, 2)
        hi = lo + rng.uniform(0.2, 3.0, 2)
        z_lo = float(rng.uniform(-1.5, 0.5))
        z_hi = z_lo + float(rng.uniform(0.2, 1.5))
        margin = float(rng.choice([0.1, 0.3]))
        most = int(rng.choice([50, 400]))
        got = index.rays_at(axes, lo, hi, z_lo, z_hi, margin, most)
        assert got == _reference_rays(index, axes, lo, hi, z_lo, z_hi, margin, most)
        seen.update(name for name, n in zip(("through", "hidden", "stopped"), got, strict=True) if n)
    assert seen == {"through", "hidden", "stopped"}  # every kind of ray was counted somewhere


def test_the_ray_count_s_edge_cases_are_the_array_definition_s():
    """Rays parallel to a region's axis (points level with the sensor, straight ahead), a region
    holding the sensor, and regions across the sensor's back (their directions wrap past +-pi)."""
    from latte.frame import prepare_frame
    from latte.synthetic import make_scene

    ahead = np.c_[np.linspace(5.0, 30.0, 60), np.zeros(60), np.zeros(60), np.zeros(60)]  # on y = 0 and z = 0
    behind = np.c_[np.linspace(-30.0, -5.0, 60), np.linspace(-0.5, 0.5, 60), np.zeros(60), np.zeros(60)]
    points = np.vstack([make_scene(2).points, ahead, behind]).astype(np.float32)
    index = prepare_frame(points).index
    cases = [(np.eye(2), np.array([10.0, -1.0]), np.array([12.0, 1.0]), -0.5, 0.5),  # parallel rays
             (np.eye(2), np.array([-1.0, -1.0]), np.array([1.0, 1.0]), -0.5, 0.5),  # holds the sensor
             (np.eye(2), np.array([-20.0, -1.0]), np.array([-18.0, 1.0]), -0.5, 0.5),  # across -x
             (np.array([[0.0, 1.0], [-1.0, 0.0]]), np.array([-1.0, 15.0]), np.array([1.0, 17.0]), -0.5, 0.5)]
    counted = []
    for axes, lo, hi, z_lo, z_hi in cases:
        got = index.rays_at(axes, lo, hi, z_lo, z_hi, 0.3)
        assert got == _reference_rays(index, axes, lo, hi, z_lo, z_hi, 0.3), (lo, hi)
        counted.append(sum(got))
    assert counted[1] == 0 and counted[0] > 0 and counted[2] > 0 and counted[3] > 0


def test_warm_ups_compile_the_kernels():
    from latte.oneclick import warm_up

    warm_up()  # what latte serve runs at start
    assert boxquery._members.signatures and boxquery._outside.signatures and lshape._yaw_scores.signatures
    assert boxquery._ray_counts.signatures and boxquery._rays_cross.signatures
