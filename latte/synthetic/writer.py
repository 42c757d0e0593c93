"""Synthetic recordings written to disk in the KITTI raw layout, with truth and COCO masks."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

from latte.calibration import KITTI_IMAGE_SIZE, Calibration
from latte.segmentation.coco import mask_annotation
from latte.synthetic.scene import DETECTOR_WORDS, Scene


def _coco_instances(scene: Scene, frame_id: str, image_name: str) -> dict:
    height, width = scene.image.shape[:2]
    categories = sorted({DETECTOR_WORDS[o.label] for o in scene.objects if o.is_object})
    cat_ids = {name: i + 1 for i, name in enumerate(categories)}
    annotations = []
    for obj in scene.objects:
        mask = scene.masks.get(obj.id)
        if mask is None:
            continue
        contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        polygons = [c.reshape(-1).astype(float).tolist() for c in contours if len(c) >= 3]
        if not polygons:
            continue
        annotations.append(mask_annotation(len(annotations) + 1, 1, cat_ids[DETECTOR_WORDS[obj.label]], mask,
                                           polygons, score=1.0, track_id=obj.track_id))
    return {
        "info": {"description": f"synthetic instance masks of frame {frame_id}"},
        "images": [{"id": 1, "file_name": image_name, "width": width, "height": height}],
        "annotations": annotations,
        "categories": [{"id": i, "name": n} for n, i in cat_ids.items()],
    }


def write_raw_sequence(scenes: list[Scene], root: Path | str, date: str = "2000_01_01", drive: int = 1) -> Path:
    """Write scenes in the KITTI raw layout under ``root``; return the drive folder.

    Beside the raw layout's files each frame gets ``instances/<frame>.json`` (COCO
    instance masks, detector words as categories), ``label_2/<frame>.txt`` (KITTI
    object labels) and ``truth/<frame>.json`` (LiDAR-frame truth boxes with track
    ids, and the object id each point hit).
    """
    from latte.labels.kitti import box_to_object, format_label_line

    date_dir = Path(root) / date
    drive_dir = date_dir / f"{date}_drive_{drive:04d}_sync"
    folders = {
        name: drive_dir / name
        for name in ("velodyne_points/data", "image_02/data", "instances", "label_2", "truth")
    }
    for folder in folders.values():
        folder.mkdir(parents=True, exist_ok=True)
    calib = scenes[0].calibration
    _write_raw_calibration(date_dir, calib)
    for k, scene in enumerate(scenes):
        frame = f"{k:010d}"
        scene.points.astype("<f4").tofile(folders["velodyne_points/data"] / f"{frame}.bin")
        cv2.imwrite(str(folders["image_02/data"] / f"{frame}.png"), cv2.cvtColor(scene.image, cv2.COLOR_RGB2BGR))
        coco = _coco_instances(scene, frame, f"{frame}.png")
        (folders["instances"] / f"{frame}.json").write_text(json.dumps(coco))
        lines = [format_label_line(box_to_object(o.box, calib, o.label)) for o in scene.objects if o.is_object]
        (folders["label_2"] / f"{frame}.txt").write_text("\n".join(lines) + "\n")
        truth = {
            "objects": [
                {"id": o.id, "track_id": o.track_id, "label": o.label, "center": list(o.box.center),
                 "size": list(o.box.size), "yaw": o.box.yaw}
                for o in scene.objects
            ],
        }
        (folders["truth"] / f"{frame}.json").write_text(json.dumps(truth))
        np.save(folders["truth"] / f"{frame}_point_ids.npy", scene.point_ids.astype(np.int16))
    return drive_dir


def _write_raw_calibration(date_dir: Path, calib: Calibration) -> None:
    def row(values: np.ndarray) -> str:
        return " ".join(f"{v:.6e}" for v in np.asarray(values).reshape(-1))

    width, height = calib.image_size or KITTI_IMAGE_SIZE
    cam = [
        "calib_time: synthetic",
        f"S_rect_02: {width:.6e} {height:.6e}",
        f"R_rect_00: {row(calib.R0_rect)}",
        f"P_rect_02: {row(calib.P2)}",
    ]
    velo = ["calib_time: synthetic", f"R: {row(calib.T_cam_velo[:3, :3])}", f"T: {row(calib.T_cam_velo[:3, 3])}"]
    (date_dir / "calib_cam_to_cam.txt").write_text("\n".join(cam) + "\n")
    (date_dir / "calib_velo_to_cam.txt").write_text("\n".join(velo) + "\n")
