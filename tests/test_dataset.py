import numpy as np
import pytest

from latte.dataset import Dataset, DatasetError, UnknownIdError, load_points
from latte.synthetic import kitti_like_calibration

OBJ_CALIB = (
    "P2: 721.5 0 609.6 44.9 0 721.5 172.9 0.2 0 0 1 0.003\n"
    "R0_rect: 1 0 0 0 1 0 0 0 1\n"
    "Tr_velo_to_cam: 0 -1 0 0 0 0 -1 -0.08 1 0 0 -0.27\n"
)
RAW_CAM = "P_rect_02: 721.5 0 609.6 44.9 0 721.5 172.9 0.2 0 0 1 0.003\nR_rect_00: 1 0 0 0 1 0 0 0 1\n"
RAW_VELO = "R: 0 -1 0 0 0 -1 1 0 0\nT: 0 -0.08 -0.27\n"


def _bin(path, n=10):
    path.parent.mkdir(parents=True, exist_ok=True)
    np.arange(n * 4, dtype="<f4").reshape(n, 4).tofile(path)


@pytest.fixture()
def three_layouts(tmp_path):
    obj = tmp_path / "kitti" / "object" / "training"
    for stem in ("000000", "000001"):
        _bin(obj / "velodyne" / f"{stem}.bin")
        (obj / "calib").mkdir(parents=True, exist_ok=True)
        (obj / "calib" / f"{stem}.txt").write_text(OBJ_CALIB)
    raw = tmp_path / "raw" / "2011_09_26"
    for stem in ("0000000000", "0000000001", "0000000002"):
        _bin(raw / "2011_09_26_drive_0001_sync" / "velodyne_points" / "data" / f"{stem}.bin")
    (raw / "calib_cam_to_cam.txt").write_text(RAW_CAM)
    (raw / "calib_velo_to_cam.txt").write_text(RAW_VELO)
    latte = tmp_path / "latte" / "4_drive_0005_sync"
    _bin(latte / "bin_data" / "000140.bin")
    (latte / "calib").mkdir(parents=True)
    (latte / "calib" / "calib_cam_to_cam.txt").write_text(RAW_CAM)
    (latte / "calib" / "calib_velo_to_cam.txt").write_text(RAW_VELO)
    return tmp_path


def test_discovers_all_three_layouts(three_layouts):
    dataset = Dataset.discover(three_layouts)
    layouts = {s.id: (s.layout, len(s.frames)) for s in dataset.sequences.values()}
    assert layouts == {
        "object-training": ("kitti_object", 2),
        "2011_09_26_drive_0001_sync": ("kitti_raw", 3),
        "4_drive_0005_sync": ("latte", 1),
    }
    for seq in dataset.sequences.values():
        assert seq.has_calibration


def test_ids_are_stable_whatever_folder_is_named(three_layouts):
    whole = Dataset.discover(three_layouts)
    one = Dataset.discover(three_layouts / "raw" / "2011_09_26" / "2011_09_26_drive_0001_sync")
    assert list(one.sequences) == ["2011_09_26_drive_0001_sync"]
    name = "2011_09_26_drive_0001_sync"
    assert one.sequences[name].frame_ids == whole.sequence(name).frame_ids


def test_colliding_names_get_parent_prefixes(tmp_path):
    for parent in ("a", "b"):
        _bin(tmp_path / parent / "drive" / "bin_data" / "000000.bin")
    ids = sorted(Dataset.discover(tmp_path).sequences)
    assert ids == ["a-drive", "b-drive"]


def test_calibration_of_each_layout_loads_the_same_matrices(three_layouts):
    from latte.dataset import load_calibration

    dataset = Dataset.discover(three_layouts)
    expected = kitti_like_calibration()
    for seq in dataset.sequences.values():
        calib = load_calibration(seq.frames[0])
        assert np.allclose(calib.P2, expected.P2)
        assert np.allclose(calib.T_cam_velo, expected.T_cam_velo)


def test_unknown_ids_are_errors_not_paths(three_layouts):
    dataset = Dataset.discover(three_layouts)
    with pytest.raises(UnknownIdError, match="no sequence"):
        dataset.sequence("../../etc")
    with pytest.raises(UnknownIdError, match="no frame"):
        dataset.frame("object-training", "999999")


def test_truncated_scan_names_the_file(tmp_path):
    path = tmp_path / "000000.bin"
    path.write_bytes(b"\0" * 18)
    with pytest.raises(DatasetError, match=r"000000\.bin.*not a multiple of 16"):
        load_points(path)


def test_nan_coordinates_are_refused(tmp_path):
    path = tmp_path / "000000.bin"
    np.array([[1, 2, np.nan, 0.5], [1, 2, 3, 0.5]], dtype="<f4").tofile(path)
    with pytest.raises(DatasetError, match="1 points with NaN"):
        load_points(path)


def test_missing_data_folder_is_a_clear_error(tmp_path):
    with pytest.raises(DatasetError, match="does not exist"):
        Dataset.discover(tmp_path / "nowhere")


def test_real_data_folder_lists_both_recordings(kitti_data):
    dataset = Dataset.discover(kitti_data)
    assert {s.id: s.layout for s in dataset.sequences.values()} == {
        "object-training": "kitti_object", "argoverse-training": "kitti_object",
        "2011_09_26_drive_unknown_sync": "kitti_raw"}
    obj = dataset.sequence("object-training")
    assert obj.frame_ids == [f"{i:06d}" for i in (*range(8), 10, 15, 19, 20, 21, 1545)]
    assert all(f.label is not None and f.image is not None for f in obj.frames)
    argo = dataset.sequence("argoverse-training")  # another sensor, no images
    assert argo.frame_ids == ["000000", "000001", "000002"]
    assert all(f.label is not None and f.image is None and f.calib for f in argo.frames)
    assert 80_000 < len(load_points(argo.frames[0].velodyne)) < 95_000
    raw = dataset.sequence("2011_09_26_drive_unknown_sync")
    assert len(raw.frames) == 30
    points = load_points(raw.frames[0].velodyne)
    assert points.dtype == np.float32 and 100_000 < len(points) < 130_000
