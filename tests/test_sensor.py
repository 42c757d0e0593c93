"""The sensor model: measured from the scans, and what one-click and proposals derive from it."""

from __future__ import annotations

import math
import re
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest

from latte.evaluation import matched
from latte.frame import prepare_frame
from latte.geometry import bev_iou
from latte.oneclick import NoObjectError, OneClickConfig, one_click
from latte.oneclick.config import POINT_COUNTS, for_sensor
from latte.proposals import ProposalConfig, propose
from latte.sensor import REFERENCE_SENSOR, SensorModel, every_other_ring, measure_sensor, scan_rings
from latte.synthetic import LidarConfig, make_scene

SENSORS = {32: LidarConfig(beams=32, azimuth_steps=1800), 64: LidarConfig(), 128: LidarConfig(beams=128)}


@pytest.mark.parametrize("beams", sorted(SENSORS))
def test_the_beams_and_the_azimuth_step_are_read_off_the_scan(beams):
    lidar = SENSORS[beams]
    sensor = measure_sensor(make_scene(0, lidar=lidar).points)
    hi, lo = lidar.elevation_deg
    assert math.degrees(sensor.vertical_step) == pytest.approx((hi - lo) / (lidar.beams - 1), rel=0.05)
    assert math.degrees(sensor.azimuth_step) == pytest.approx(360.0 / lidar.azimuth_steps, rel=0.05)
    assert math.degrees(sensor.top_elevation) == pytest.approx(hi, abs=0.05)


def test_too_few_points_say_nothing_and_the_reference_stands_in():
    sensor = measure_sensor(np.array([[5.0, 0.0, -1.0, 0.0], [6.0, 1.0, -1.0, 0.0]], dtype=np.float32))
    assert (sensor.vertical_step, sensor.azimuth_step) == (REFERENCE_SENSOR.vertical_step,
                                                            REFERENCE_SENSOR.azimuth_step)
    assert sensor.density == 1.0


def test_density_moves_in_half_octaves_and_counts_scale_down_only():
    ref = REFERENCE_SENSOR
    near = SensorModel(ref.vertical_step * 1.06, ref.azimuth_step, None)  # one scan's measuring noise
    half = SensorModel(ref.vertical_step * 1.9, ref.azimuth_step, None)
    dense = SensorModel(ref.vertical_step / 2, ref.azimuth_step, None)
    assert near.density == 1.0 and half.density == pytest.approx(0.5) and dense.density == pytest.approx(2.0)
    assert half.points(12) == 6 and half.points(4) == 3 and dense.points(12) == 12
    assert ref.points(2) == 2  # a count under the floor is kept


def test_a_config_is_set_for_a_sensor_once():
    half = SensorModel(REFERENCE_SENSOR.vertical_step * 2, REFERENCE_SENSOR.azimuth_step, None)
    config = for_sensor(OneClickConfig(), half)
    assert config.min_points == 3 and config.mirror_body_points == 5 and config.ground_min_points == 5
    assert config.few_points == OneClickConfig().few_points  # evidence for a shape is not scaled
    assert for_sensor(config, half) is config
    back = for_sensor(config, REFERENCE_SENSOR)
    assert back.mirror_body_points == 10 and back.ground_min_points == 10
    proposals = ProposalConfig().for_sensor(half)
    assert proposals.min_points == 6 and proposals.for_sensor(half) is proposals
    assert proposals.rough_samples == ProposalConfig().rough_samples


def test_a_kitti_scan_s_rings_are_numbered_and_half_of_them_measure_as_half_the_beams(kitti_object):
    points = np.fromfile(kitti_object / "velodyne" / "000010.bin", dtype=np.float32).reshape(-1, 4)
    rings = scan_rings(points)
    assert rings is not None and len(np.unique(rings)) == 64  # the HDL-64E's
    half = every_other_ring(points)
    assert len(half) == np.count_nonzero(rings % 2 == 0)
    full_sensor, half_sensor = measure_sensor(points), measure_sensor(half)
    assert full_sensor.density == 1.0 and half_sensor.density == pytest.approx(0.5)
    assert half_sensor.azimuth_step == pytest.approx(full_sensor.azimuth_step, rel=0.05)


def test_a_scan_not_stored_ring_by_ring_has_no_rings_to_drop():
    scene = make_scene(0)
    shuffled = scene.points[np.random.default_rng(0).permutation(len(scene.points))]
    assert scan_rings(shuffled) is None
    with pytest.raises(ValueError, match="ring after ring"):
        every_other_ring(shuffled)


def _boxes(seed: int, beams: int):
    scene = make_scene(seed, lidar=SENSORS[beams])
    index = prepare_frame(scene.points).index
    out = {}
    for obj in scene.objects:
        if not obj.is_object or not np.any(scene.point_ids == obj.id):
            continue
        click = index.object_xyz[np.argmin(np.linalg.norm(index.object_xyz - np.asarray(obj.box.center), axis=1))]
        try:
            out[obj.id] = one_click(index, click).box
        except NoObjectError:
            out[obj.id] = None
    sure = [p.box for p in propose(index) if p.score >= 0.5]
    truth = [o.box for o in scene.objects if o.is_object]
    return scene, out, len(matched(sure, truth))


def test_one_click_and_proposals_agree_across_a_32_a_64_and_a_128_beam_sensor():
    for seed in range(4):
        seen = {beams: _boxes(seed, beams) for beams in SENSORS}
        sparse_scene = seen[32][0]
        for obj in sparse_scene.objects:
            if not obj.is_object or np.count_nonzero(sparse_scene.point_ids == obj.id) < 40:
                continue  # three beams on a cyclist at 37 m tell no class
            boxes = {beams: seen[beams][1][obj.id] for beams in SENSORS}
            assert all(b is not None for b in boxes.values()), (seed, obj.label, boxes)
            for beams, box in boxes.items():
                assert bev_iou(box, obj.box) >= 0.7, (seed, obj.label, beams)
                assert bev_iou(box, boxes[64]) >= 0.7, (seed, obj.label, beams)
        right = {beams: seen[beams][2] for beams in SENSORS}
        # within one sure proposal of the 64-beam's (seed 3's van, boxed a car by 128 beams, scores 0.40)
        assert all(abs(right[b] - right[64]) <= 1 for b in SENSORS), (seed, right)


SENSOR_LITERALS = [r"0\.006\b", r"scan_step: float = 0\.25", r"scan_ring: float = 0\.15", r"HDL-64E's upper block"]


def test_no_setting_writes_the_hdl_64e_s_numbers_down():
    root = Path(__file__).resolve().parents[1] / "latte"
    configs = [root / "oneclick" / "config.py", root / "proposals" / "config.py", root / "proposals" / "scoring.py",
               root / "ground.py", root / "tracking" / "config.py", root / "tracking" / "refit.py"]
    text = "\n".join(p.read_text() for p in configs)
    for literal in SENSOR_LITERALS:
        assert re.search(literal, text) is None, literal
    counted = {f.name for f in fields(OneClickConfig)}
    assert set(POINT_COUNTS) <= counted


def test_a_recording_s_frames_share_the_sensor_measured_on_its_first(synthetic_root):
    from latte.dataset import Dataset
    from latte.frame import SensorCache

    seq = next(iter(Dataset.discover(synthetic_root).sequences.values()))
    sensors = SensorCache()
    first, second = (sensors.read(ref) for ref in seq.frames[:2])
    assert first.sensor is second.sensor is sensors.sensors[seq.id]
    assert second.index.sensor is first.sensor
    assert first.sensor == measure_sensor(first.points)  # the first frame's own scan
