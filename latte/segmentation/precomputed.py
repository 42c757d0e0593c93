"""Precomputed instance masks: a COCO instances file per frame (polygons or RLE).

The file for a frame is ``<sequence folder>/instances/<frame id>.json``; its
category names are the detector's words (they go through the keyword table).
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
from pycocotools import mask as coco_mask

from latte.segmentation.base import Instance, box_of
from latte.segmentation.coco import quiet_pycocotools


class InstancesFileError(ValueError):
    """An instances file that cannot be read or does not fit its image."""


def instances_path(sequence_root: Path, frame_id: str) -> Path:
    return Path(sequence_root) / "instances" / f"{frame_id}.json"


def _decode(segmentation, height: int, width: int) -> np.ndarray:
    if isinstance(segmentation, list):  # polygons [[x0, y0, x1, y1, ...], ...]
        mask = np.zeros((height, width), dtype=np.uint8)
        for polygon in segmentation:
            points = np.round(np.asarray(polygon, dtype=np.float64).reshape(-1, 2)).astype(np.int32)
            if len(points) >= 3:
                cv2.fillPoly(mask, [points], 1)
        return mask.astype(bool)
    if isinstance(segmentation, dict) and "counts" in segmentation:
        rle = segmentation
        with quiet_pycocotools():
            if isinstance(rle["counts"], list):
                rle = coco_mask.frPyObjects(rle, height, width)
            return coco_mask.decode(rle).astype(bool)
    raise InstancesFileError(f"unknown segmentation encoding {type(segmentation).__name__}")


def load_instances(path: Path, image_size: tuple[int, int], min_score: float = 0.0) -> list[Instance]:
    """Read a COCO instances file for an image of ``(width, height)``; raise InstancesFileError."""
    try:
        doc = json.loads(Path(path).read_text())
    except (OSError, ValueError) as exc:
        raise InstancesFileError(f"cannot read instances file {path}: {exc}") from None
    return instances_from_document(doc, image_size, min_score, str(path))


def instances_from_document(doc, image_size: tuple[int, int], min_score: float = 0.0,
                            where: str = "instances document") -> list[Instance]:
    """The instances of a parsed COCO instances document (as ``load_instances`` reads from a file)."""
    try:
        names = {c["id"]: c["name"] for c in doc["categories"]}
        annotations = doc["annotations"]
    except (KeyError, TypeError) as exc:
        raise InstancesFileError(f"cannot read instances file {where}: {exc}") from None
    width, height = image_size
    instances = []
    for ann in annotations:
        score = float(ann.get("score", 1.0))
        if score < min_score:
            continue
        try:
            mask = _decode(ann["segmentation"], height, width)
            name = names[ann["category_id"]]
        except (KeyError, ValueError, TypeError) as exc:
            raise InstancesFileError(f"{where}: annotation {ann.get('id')}: {exc}") from None
        if mask.any():
            instances.append(Instance(mask, name, score, box_of(mask)))
    return instances
