"""Recordings seen by several cameras, for the tests of every camera: a SUSTechPOINTS scene with
front, left and right cameras (each rendered from the synthetic scene through its own calibration),
and a KITTI object folder with ``image_2`` and ``image_3``."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from PIL import Image
from pypcd4 import PointCloud

from latte.calibration import Calibration
from latte.synthetic import render_camera

CAMERA_YAWS = {"front": 0.0, "left": math.pi / 2, "right": -math.pi / 2}  # where each looks, LiDAR frame


def turned(calib: Calibration, yaw: float) -> Calibration:
    """``calib``'s camera turned ``yaw`` about the LiDAR's z axis (left positive), about the LiDAR."""
    c, s = math.cos(yaw), math.sin(yaw)
    undo = np.eye(4)
    undo[:2, :2] = [[c, s], [-s, c]]  # a point seen at yaw lands where the unturned camera looks
    return Calibration(P2=calib.P2, R0_rect=calib.R0_rect, T_cam_velo=calib.T_cam_velo @ undo,
                       image_size=calib.image_size)


def sustech_cameras(root: Path, scenes, size=(640, 360)) -> Path:
    """Write ``scenes`` as a SUSTechPOINTS scene with three cameras; return the scene folder."""
    scene_dir = root / "scene-cams"
    for sub in ("lidar", "calib/camera", "label"):
        (scene_dir / sub).mkdir(parents=True)
    base = scenes[0].calibration
    width, height = size
    K = np.array([[width / 2, 0.0, width / 2], [0.0, width / 2, height / 2], [0.0, 0.0, 1.0]])
    for name, yaw in CAMERA_YAWS.items():
        (scene_dir / "camera" / name).mkdir(parents=True)
        cam = turned(Calibration(P2=np.hstack([K, np.zeros((3, 1))]), R0_rect=np.eye(3),
                                 T_cam_velo=base.T_cam_velo, image_size=size), yaw)
        (scene_dir / "calib" / "camera" / f"{name}.json").write_text(json.dumps({
            "extrinsic": cam.T_rect_velo.reshape(-1).tolist(), "intrinsic": K.reshape(-1).tolist()}))
        for k, scene in enumerate(scenes):
            image, _ = render_camera(scene.objects, cam, scene.ground)
            Image.fromarray(image).save(scene_dir / "camera" / name / f"{k:06d}.jpg")
    for k, scene in enumerate(scenes):
        PointCloud.from_xyzi_points(scene.points).save(scene_dir / "lidar" / f"{k:06d}.pcd")
        objects = [{"obj_type": o.label, "obj_id": str(o.id),
                    "psr": {"position": dict(zip("xyz", o.box.center, strict=True)),
                            "rotation": {"x": 0.0, "y": 0.0, "z": o.box.yaw},
                            "scale": dict(zip("xyz", o.box.size, strict=True))}}
                   for o in scene.objects if o.is_object]
        (scene_dir / "label" / f"{k:06d}.json").write_text(json.dumps(objects))
    return scene_dir


def kitti_two_cameras(root: Path, scene, baseline: float = 0.54) -> Path:
    """One KITTI object frame with ``image_2`` and ``image_3`` (the right camera ``baseline`` m to the
    right: its P3 holds ``-fx * baseline`` more); return the object folder."""
    folder = root / "twocam" / "training"
    for sub in ("velodyne", "calib", "image_2", "image_3"):
        (folder / sub).mkdir(parents=True)
    calib = scene.calibration
    p3 = calib.P2.copy()
    p3[0, 3] -= calib.P2[0, 0] * baseline
    row = lambda m: " ".join(f"{v:.9e}" for v in np.asarray(m).reshape(-1))  # noqa: E731
    (folder / "calib" / "000000.txt").write_text("\n".join([
        f"P0: {row(calib.P2)}", f"P1: {row(calib.P2)}", f"P2: {row(calib.P2)}", f"P3: {row(p3)}",
        f"R0_rect: {row(calib.R0_rect)}", f"Tr_velo_to_cam: {row(calib.T_cam_velo[:3])}",
        f"Tr_imu_to_velo: {row(np.eye(4)[:3])}"]) + "\n")
    scene.points.astype("<f4").tofile(folder / "velodyne" / "000000.bin")
    right = Calibration(P2=p3, R0_rect=calib.R0_rect, T_cam_velo=calib.T_cam_velo, image_size=calib.image_size)
    Image.fromarray(scene.image).save(folder / "image_2" / "000000.png")
    Image.fromarray(render_camera(scene.objects, right, scene.ground)[0]).save(folder / "image_3" / "000000.png")
    return folder
