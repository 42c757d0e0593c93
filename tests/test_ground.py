from dataclasses import replace

import numpy as np
import pytest

from latte.dataset import Dataset, load_calibration, load_points
from latte.ground import SEED_GROUND_CONFIG, GroundConfig, fit_ground, segment_ground
from latte.labels.kitti import object_to_box, read_label_file
from latte.synthetic import make_scene


def _f1(pred: np.ndarray, truth: np.ndarray) -> float:
    tp = np.count_nonzero(pred & truth)
    return 2 * tp / (np.count_nonzero(pred) + np.count_nonzero(truth))


def test_flat_plane_is_recovered_exactly():
    rng = np.random.default_rng(0)
    xy = rng.uniform(-30, 30, size=(20000, 2))
    ground = np.column_stack([xy, np.full(len(xy), -1.7)])
    boxes = np.column_stack([rng.uniform(5, 8, size=(2000, 2)), rng.uniform(-1.2, 0.0, 2000)])
    pts = np.vstack([ground, boxes]).astype(np.float32)
    mask, model = segment_ground(pts, replace(GroundConfig(), ring_edges=(), sectors=1))
    assert np.allclose(model.coefficients[0], [0, 0, 1, 1.7], atol=1e-4)
    assert mask[:20000].all() and not mask[20000:].any()


@pytest.mark.parametrize(
    "name, rise",
    [("climbs ahead", lambda x, r: np.clip(x - 15, 0, None) * 0.04),
     ("falls all round", lambda x, r: -np.clip(r - 20, 0, None) * 0.03),
     ("bowl", lambda x, r: np.clip(r - 20, 0, None) * 0.03)],
)
def test_segments_follow_roads_one_plane_cannot(name, rise):
    rng = np.random.default_rng(1)
    r = rng.uniform(3, 60, 60000)  # denser near the sensor, as a LiDAR is
    a = rng.uniform(-np.pi, np.pi, len(r))
    x, y = r * np.cos(a), r * np.sin(a)
    z = -1.7 + rise(x, r) + rng.normal(0, 0.02, len(r))
    pts = np.column_stack([x, y, z]).astype(np.float32)
    single, _ = segment_ground(pts, replace(GroundConfig(), ring_edges=(), sectors=1))
    segmented, _ = segment_ground(pts)
    assert segmented.mean() > 0.95, name
    assert single.mean() < 0.8, name


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_synthetic_ground_f1(seed):
    scene = make_scene(seed)
    mask, _ = segment_ground(scene.points)
    assert _f1(mask, scene.ground_truth) >= 0.97


def test_seed_values_run_and_remove_more():
    scene = make_scene(0)
    default, _ = segment_ground(scene.points)
    seed, _ = segment_ground(scene.points, SEED_GROUND_CONFIG)
    assert seed.sum() > default.sum()  # 0.5 m removes object bottoms too
    assert _f1(seed, scene.ground_truth) < _f1(default, scene.ground_truth)


def test_degenerate_inputs():
    empty = np.zeros((0, 4), np.float32)
    mask, _ = segment_ground(empty)
    assert mask.shape == (0,)
    few = np.array([[1, 2, 3, 0], [2, 3, 4, 0]], np.float32)
    assert segment_ground(few)[0].shape == (2,)
    with pytest.raises(ValueError, match="ring_edges"):
        GroundConfig(ring_edges=(20.0, 10.0))


@pytest.mark.parametrize("config", [GroundConfig(), SEED_GROUND_CONFIG])
def test_a_scan_of_a_wall_alone_has_level_ground_under_it(config):
    """A wall is no ground: the plane through a scan of a wall alone was vertical, every point of the
    wall was "ground" and the ground's height under any position was infinite (a division by the
    normal's zero z; with 5 mm of noise, a small one).  Ground steeper than ground can be (45
    degrees even where the seed's values allow any segment plane) gives way to level ground under
    the lowest point: the wall stands on it."""
    rng = np.random.default_rng(0)
    wall = np.c_[rng.normal(10.0, 0.005, 500), rng.uniform(-2, 2, 500), rng.uniform(-1, 1, 500), np.zeros(500)]
    with np.errstate(all="raise"):
        mask, model = segment_ground(wall.astype(np.float32), config)
        z = model.ground_z(np.array([[5.0, 0.0], [10.0, 1.0], [30.0, -20.0]]))
    assert np.allclose(z, wall[:, 2].min(), atol=0.01), z
    assert mask.mean() < 0.5


def test_real_frames_keep_object_points(kitti_object):
    """>= 98 % of label-box points more than 0.3 m above the box bottom stay non-ground."""
    seq = next(iter(Dataset.discover(kitti_object).sequences.values()))
    kept = total = 0
    errors = []
    for ref in seq.frames:
        points = load_points(ref.velodyne)
        calib = load_calibration(ref)
        mask, model = segment_ground(points)
        assert 0.3 < mask.mean() < 0.7  # KITTI scans are about half ground
        for obj in read_label_file(ref.label):
            if obj.is_dontcare:
                continue
            box = object_to_box(obj, calib)
            inside = box.contains(points) & (points[:, 2] > box.bottom_z + 0.3)
            total += inside.sum()
            kept += (inside & ~mask).sum()
            errors.append(abs(model.ground_z(np.array([box.center[:2]]))[0] - box.bottom_z))
    assert kept / total >= 0.98
    assert np.mean(errors) < 0.15  # the planes pass under the labelled boxes' bottoms


def test_fit_uses_a_bounded_sample():
    scene = make_scene(5)
    model = fit_ground(scene.points, replace(GroundConfig(), max_fit_points=2000))
    mask = model.height(scene.points[:, :3]) < 0.15
    assert _f1(mask, scene.ground_truth) >= 0.95


@pytest.mark.parametrize("sectors", [1, 3, 4, 8, 12])
def test_compiled_segments_are_the_azimuth_formula_s(sectors):
    """The compiled kernel finds each point's sector from signs and boundary directions where it
    can: it must agree with floor((atan2 + pi) * sectors / 2 pi), axes and signed zeros included."""
    rng = np.random.default_rng(sectors)
    xy = rng.normal(0, 20, size=(20000, 2))
    axes = np.array([[0.0, 3.0], [0.0, -3.0], [3.0, 0.0], [-3.0, 0.0], [-3.0, -0.0], [3.0, -0.0],
                     [0.0, 0.0], [-0.0, 0.0], [0.0, -0.0], [-0.0, -0.0]])
    xy = np.vstack([xy, axes])
    config = replace(GroundConfig(), sectors=sectors)
    model = fit_ground(make_scene(0).points, config)
    angle = np.arctan2(xy[:, 1], xy[:, 0])
    sector = np.minimum(((angle + np.pi) * sectors / (2 * np.pi)).astype(int), sectors - 1)
    ring = np.searchsorted(np.square(config.ring_edges), np.square(xy).sum(axis=1), side="left")
    expected = ring * sectors + sector
    got = model.segment_of(xy)
    # A point within float rounding of a sector boundary may fall either side of it.
    near_edge = np.abs(((angle + np.pi) * sectors / (2 * np.pi) + 0.5) % 1 - 0.5) < 1e-9
    assert np.array_equal(got[~near_edge], expected[~near_edge])
    assert (got[-len(axes):] == expected[-len(axes):]).all()


def test_compiled_heights_are_each_point_s_own_plane_s():
    points = make_scene(2).points
    model = fit_ground(points)
    xyz = points[:, :3].astype(np.float64)
    coef = model.coefficients[model.segment_of(xyz)]
    expected = np.einsum("ij,ij->i", coef[:, :3], xyz) + coef[:, 3]
    assert np.allclose(model.height(xyz), expected, atol=1e-9)
    assert model.height(points[:, :3]).dtype == np.float32
    assert np.allclose(model.height(points[:, :3]), expected, atol=1e-4)


def test_warm_up_compiles_the_ground_kernels():
    from latte import ground_kernels
    from latte.compiled import warm_up

    warm_up()  # what make install and latte serve run
    assert ground_kernels.fit_planes.signatures and ground_kernels.heights.signatures
    assert ground_kernels.segment_ids.signatures


def test_the_lowest_point_start_finds_the_road_a_tree_lined_street_hides(kitti_data):
    """Argoverse's first sweep (the tuning part): parked cars, walls and trees lift the points below the
    mean height (the seed's start) off the road, and the global plane lay 1.2 m up, a sector's on a
    canopy 2 m up.  The default sees the seed's plane far over the one the innermost ring's lowest
    points give and starts from the lowest points: the planes pass under the labelled objects (their
    KITTI-layout centres lowered by half their height: Argoverse's conversion gives the box's centre)."""
    seq = Dataset.discover(kitti_data).sequences["argoverse-training"]
    ref = seq.frame("000000")
    points, calib = load_points(ref.velodyne), load_calibration(ref)
    boxes = [object_to_box(o, calib) for o in read_label_file(ref.label) if not o.is_dontcare]
    boxes = [b for b in boxes if np.hypot(*b.center[:2]) <= 50 and np.count_nonzero(b.contains(points)) >= 10]
    centres = np.array([b.center[:2] for b in boxes])
    bottoms = np.array([b.center[2] - b.size[2] for b in boxes])  # the lowered box's bottom
    configs = {"default": GroundConfig(), "unchecked": replace(GroundConfig(), lowest_points=0),
               "lowest": replace(GroundConfig(), seed_points=20, sectors=16)}
    errors = {k: np.median(np.abs(fit_ground(points, c).ground_z(centres) - bottoms)) for k, c in configs.items()}
    assert len(boxes) >= 20 and errors["default"] <= 0.1 < 0.2 < errors["unchecked"], errors
    assert errors["default"] == errors["lowest"]  # it gave way to the lowest start, 16 sectors a ring


def test_where_the_seed_s_start_finds_the_road_it_stays(kitti_data):
    """On KITTI's scans the seed's plane and the lowest points' agree (within 5 cm): the planes are the
    seed's start's, bit for bit (one-click's boxes on the raw drive depend on them)."""
    seq = Dataset.discover(kitti_data).sequences["object-training"]
    for frame_id in ("000000", "000010", "001545"):
        points = load_points(seq.frame(frame_id).velodyne)
        checked, unchecked = fit_ground(points), fit_ground(points, replace(GroundConfig(), lowest_points=0))
        assert np.array_equal(checked.coefficients, unchecked.coefficients), frame_id
        assert checked.config.seed_points == 0
