import numpy as np
import pytest

from latte.calibration import Calibration, CalibrationError
from latte.dataset import Dataset, load_calibration, load_points
from latte.labels.kitti import box_to_object, object_to_box, read_label_file
from latte.synthetic import kitti_like_calibration


def test_velo_rect_round_trip():
    calib = kitti_like_calibration()
    pts = np.random.default_rng(0).uniform(-50, 50, size=(100, 3))
    assert np.allclose(calib.rect_to_velo(calib.velo_to_rect(pts)), pts)


def test_projection_of_a_point_ahead_lands_near_the_principal_point():
    calib = kitti_like_calibration()
    uv, depth = calib.project_velo(np.array([[20.0, 0.0, -0.08]]))  # straight ahead at the camera's height
    assert depth[0] == pytest.approx(20.0 - 0.27, abs=1e-6)
    assert uv[0, 0] == pytest.approx(609.6 + 44.9 / 19.73, abs=0.5)
    assert uv[0, 1] == pytest.approx(172.9, abs=0.5)


def test_points_behind_the_camera_are_out_of_view():
    calib = kitti_like_calibration()
    uv, depth = calib.project_velo(np.array([[-10.0, 0.0, 0.0]]))
    assert not calib.in_image(uv, depth, 1242, 375)[0]


def test_missing_matrix_is_a_clear_error(tmp_path):
    path = tmp_path / "000000.txt"
    path.write_text("P2: 1 0 0 0 0 1 0 0 0 0 1 0\nR0_rect: 1 0 0 0 1 0 0 0 1\n")
    with pytest.raises(CalibrationError, match="Tr_velo_to_cam"):
        Calibration.from_object_file(path)
    with pytest.raises(CalibrationError, match="cannot read"):
        Calibration.from_object_file(tmp_path / "absent.txt")


def test_both_real_formats_project_points_into_the_image(kitti_data):
    dataset = Dataset.discover(kitti_data)
    for seq in dataset.sequences.values():
        ref = seq.frames[0]
        calib = load_calibration(ref)
        points = load_points(ref.velodyne)
        uv, depth = calib.project_velo(points)
        share = calib.in_image(uv, depth, 1242, 375).mean()
        assert 0.08 < share < 0.25, (seq.id, share)  # about 14 % of a KITTI scan is in view


def test_label_boxes_round_trip_through_calibration(kitti_object):
    dataset = Dataset.discover(kitti_object)
    seq = next(iter(dataset.sequences.values()))
    for ref in seq.frames:
        calib = load_calibration(ref)
        for obj in read_label_file(ref.label):
            if obj.is_dontcare:
                continue
            back = box_to_object(object_to_box(obj, calib), calib, obj.type)
            assert np.allclose(back.location, obj.location, atol=1e-6)
            assert np.allclose(back.dimensions, obj.dimensions)
            # R0_rect tilts the frames a little, so a yaw about LiDAR z is not exactly one about camera y.
            assert abs(np.angle(np.exp(1j * (back.rotation_y - obj.rotation_y)))) < 1e-3
