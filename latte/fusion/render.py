"""Pictures for the page: the image with its instance masks drawn, and an object's crop."""

from __future__ import annotations

import cv2
import numpy as np

from latte.calibration import Calibration
from latte.geometry import Box3D
from latte.labels.kitti import project_box_2d
from latte.segmentation.base import Instance


def masked_image(image: np.ndarray, instances: list[Instance]) -> np.ndarray:
    """Return a copy of the (H, W, 3) RGB image with each mask tinted, boxed and captioned."""
    out = image.copy()
    for k, inst in enumerate(instances):
        hue = int((k * 137.508) % 180)
        colour = cv2.cvtColor(np.uint8([[[hue, 200, 255]]]), cv2.COLOR_HSV2RGB)[0, 0].astype(np.float64)
        out[inst.mask] = (0.5 * out[inst.mask] + 0.5 * colour).astype(np.uint8)
        left, top, right, bottom = (int(v) for v in inst.box)
        rgb = tuple(int(c) for c in colour)
        cv2.rectangle(out, (left, top), (right, bottom), rgb, 2)
        cv2.putText(out, f"{inst.class_name} {inst.score:.2f}", (left, max(12, top - 4)),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.5, rgb, 1, cv2.LINE_AA)
    return out


def crop(image: np.ndarray, box: Box3D, calib: Calibration, margin: int = 4) -> np.ndarray | None:
    """Return the image region under a LiDAR-frame box's projection, or None when it is out of view."""
    height, width = image.shape[:2]
    projected = project_box_2d(box, calib, (width, height))
    if projected is None:
        return None
    (left, top, right, bottom), _ = projected
    l, t = max(0, int(left) - margin), max(0, int(top) - margin)
    r, b = min(width, int(np.ceil(right)) + margin), min(height, int(np.ceil(bottom)) + margin)
    return image[t:b, l:r].copy()
