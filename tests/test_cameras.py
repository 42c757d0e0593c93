"""Every camera of a frame: KITTI's image_2 and image_3 (P2, P3), SUSTechPOINTS' front, left and
right, each with its own calibration; the routes serve each camera's image, calibration and fusion."""

from __future__ import annotations

import numpy as np
import pytest
from camera_scenes import kitti_two_cameras, sustech_cameras

from latte.calibration import Calibration
from latte.dataset import Dataset, UnknownIdError, load_calibration
from latte.segmentation.classifier import CropLabel
from latte.segmentation.sources import ModelSlot
from latte.synthetic import make_scene, write_raw_sequence


@pytest.fixture(scope="module")
def scene():
    return make_scene(seed=5)


@pytest.fixture(scope="module")
def data(tmp_path_factory, scene):
    root = tmp_path_factory.mktemp("cameras")
    sustech_cameras(root, [scene])
    kitti_two_cameras(root, scene)
    return root


class SeesACar:
    """A crop classifier whose answer the test sets: every crop it is given is a sports car."""

    crops: list = []

    def classify(self, crop):
        self.crops.append(crop.shape)
        return CropLabel("Car", 0.9, "sports car", (("sports car", 0.9),))


@pytest.fixture()
def client(data, tmp_path):
    from app import create_app

    app = create_app({"DATA_DIR": str(data), "ANNOTATIONS_DIR": str(tmp_path / "a"), "TESTING": True})
    app.extensions["latte"].classifier = ModelSlot(SeesACar)
    return app.test_client()


def test_every_camera_of_a_frame_is_listed_with_its_own_calibration(data, scene):
    dataset = Dataset.discover(data)
    sus = dataset.sequence("scene-cams").frames[0]
    assert sus.camera_names == ["front", "left", "right"]  # front first, then by name
    assert sus.image.parent.name == "front" and sus.camera("front") is sus
    ahead, left = [10.0, 0.0, -1.0], [0.0, 10.0, -1.0]
    for name, seen, unseen in (("front", ahead, left), ("left", left, ahead)):
        calib = load_calibration(sus.camera(name))
        uv, depth = calib.project_velo(np.array([seen, unseen]))
        assert depth[0] > 9 and np.all(np.isfinite(uv[0])) and np.isnan(uv[1]).all(), name
    kitti = dataset.sequence("twocam-training").frames[0]
    assert kitti.camera_names == ["image_2", "image_3"] and kitti.image.parent.name == "image_2"
    right = kitti.camera("image_3")
    assert right.image.parent.name == "image_3" and right.label == kitti.label and right.velodyne == kitti.velodyne
    p2, p3 = load_calibration(kitti).P2, load_calibration(right).P2
    assert np.allclose(p2, scene.calibration.P2) and np.isclose(p2[0, 3] - p3[0, 3], p2[0, 0] * 0.54)
    with pytest.raises(UnknownIdError, match="no camera 'image_9'"):
        kitti.camera("image_9")


def test_a_raw_drive_with_image_03_reads_p_rect_03(tmp_path):
    drive = write_raw_sequence([make_scene(seed=2)], tmp_path / "d")
    (drive / "image_03" / "data").mkdir(parents=True)
    left = drive / "image_02" / "data" / "0000000000.png"
    (drive / "image_03" / "data" / "0000000000.png").write_bytes(left.read_bytes())
    cam = drive.parent / "calib_cam_to_cam.txt"
    p3 = "7.215377e+02 0 6.095593e+02 -3.395242e+02 0 7.215377e+02 1.728540e+02 2.199936e+00 0 0 1 2.729905e-03"
    cam.write_text(cam.read_text() + f"S_rect_03: 1.242000e+03 3.750000e+02\nP_rect_03: {p3}\n")
    [seq] = Dataset.discover(tmp_path / "d").sequences.values()
    ref = seq.frames[0]
    assert ref.camera_names == ["image_02", "image_03"]
    calib = load_calibration(ref.camera("image_03"))
    assert np.allclose(calib.P2.reshape(-1), [float(v) for v in p3.split()]) and calib.image_size == (1242, 375)
    assert not np.allclose(load_calibration(ref).P2, calib.P2)


def test_the_routes_serve_each_cameras_image_calibration_and_label(client, data, scene):
    base = "/api/frames/scene-cams/000000"
    body = client.get(f"{base}/calibration").get_json()
    assert [c["name"] for c in body["cameras"]] == ["front", "left", "right"]
    assert body["P2"] == body["cameras"][0]["calibration"]["P2"]  # the first camera's, as before
    left = Calibration(P2=body["cameras"][1]["calibration"]["P2"], R0_rect=np.eye(3),
                       T_cam_velo=body["cameras"][1]["calibration"]["T_cam_velo"])
    assert np.allclose(left.T_cam_velo, load_calibration(Dataset.discover(data).frame("scene-cams", "000000")
                                                         .camera("left")).T_cam_velo)
    def image(query=""):
        response = client.get(f"{base}/image{query}")
        data = response.data
        response.close()
        return data

    front_jpg, left_jpg = image(), image("?camera=left")
    assert left_jpg == (data / "scene-cams" / "camera" / "left" / "000000.jpg").read_bytes() != front_jpg
    assert client.get(f"{base}/image?camera=rear").status_code == 404
    assert client.get(f"{base}/image?camera=../front").status_code == 404  # looked up, never joined into a path
    # A box beside the car, on its left: in the left camera's view, not the front one's or the right's.
    # (No masks file and no Mask R-CNN here: the crop classifier answers, for the crop that camera cut.)
    beside = {"id": "b", "center": [0.0, 8.0, -1.0], "size": [4.0, 1.8, 1.5], "yaw": 0.0}
    answers = {camera: client.post(f"{base}/label", json={"box": beside, "camera": camera}).get_json()
               for camera in ("front", "left", "right")}
    assert answers["left"]["in_fov"] and answers["left"]["label"] == "Car"
    assert answers["left"]["source"] == "classifier" and answers["left"]["crop_url"].startswith("data:image/jpeg")
    assert not answers["front"]["in_fov"] and not answers["right"]["in_fov"]
    assert answers["front"]["label"] is None and answers["right"]["crop_url"] is None
    r = client.post(f"{base}/segmentation", json={"source": "masks", "camera": "left"})
    assert r.status_code == 503 and "first camera" in r.get_json()["detail"]
    assert client.post(f"{base}/segmentation", json={"camera": 3}).status_code == 400
    assert client.post(f"{base}/label", json={"box": beside, "camera": "rear"}).status_code == 404


def test_a_frame_without_images_lists_no_camera(tmp_path):
    from app import create_app

    drive = write_raw_sequence([make_scene(seed=2)], tmp_path / "d")
    for png in (drive / "image_02" / "data").glob("*.png"):
        png.unlink()
    client = create_app({"DATA_DIR": str(tmp_path / "d"), "ANNOTATIONS_DIR": str(tmp_path / "a")}).test_client()
    body = client.get(f"/api/frames/{drive.name}/0000000000/calibration").get_json()
    assert body["cameras"] == [] and body["P2"]  # the calibration is still the frame's
    assert client.get(f"/api/frames/{drive.name}/0000000000/image").status_code == 404
