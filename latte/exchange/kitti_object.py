"""A saved box in KITTI's object form: the fields only a human knows kept from an import while the box
is unchanged, the 2D box and truncation projected otherwise; what cannot be written is said."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from latte.annotation import BoxAnnotation
from latte.calibration import Calibration
from latte.exchange.common import geometry_of
from latte.geometry import Box3D
from latte.labels.attributes import set_occluded, set_truncated
from latte.labels.kitti import (
    KittiObject,
    box_to_object,
    project_box_2d,
)


class NotWritten(ValueError):
    """A box that an export cannot write; the message says why and what to do."""


def _number(value, what: str, lo: float = -math.inf, hi: float = math.inf) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not lo <= value <= hi:
        raise ValueError(f"{what} must be a number in [{lo}, {hi}], got {value!r:.40}")
    return float(value)


def kitti_fields(box: BoxAnnotation) -> dict:
    """The box's ``attributes["kitti"]`` (the imported label's human fields), checked; {} without any.

    The attributes are the user's to write: a malformed value raises NotWritten naming
    it, never a crash in the middle of an export.
    """
    kitti = box.attributes.get("kitti")
    if kitti is None:
        return {}
    try:
        if not isinstance(kitti, dict):
            raise ValueError(f"must be an object, got {type(kitti).__name__}")
        out = dict(kitti)
        if "geometry" in kitti:
            if not isinstance(kitti["geometry"], list) or len(kitti["geometry"]) != 7:
                raise ValueError("geometry must be 7 numbers (centre, size, yaw)")
            out["geometry"] = [_number(v, "geometry") for v in kitti["geometry"]]
        if "bbox" in kitti:
            if not isinstance(kitti["bbox"], list) or len(kitti["bbox"]) != 4:
                raise ValueError("bbox must be 4 numbers (left, top, right, bottom)")
            out["bbox"] = [_number(v, "bbox") for v in kitti["bbox"]]
        if "truncated" in kitti:
            out["truncated"] = _number(kitti["truncated"], "truncated", 0.0, 2.0)
        if "occluded" in kitti:
            occluded = kitti["occluded"]
            if isinstance(occluded, bool) or occluded not in (0, 1, 2, 3):
                raise ValueError(f"occluded must be 0, 1, 2 or 3, got {occluded!r:.40}")
        if "alpha" in kitti:
            out["alpha"] = _number(kitti["alpha"], "alpha", -4.0, 4.0)
        if "geometry" in out and not {"bbox", "truncated"} <= set(out):
            raise ValueError("geometry needs its bbox and truncated")
    except ValueError as exc:
        raise NotWritten(f"box {box.id}: attributes.kitti is malformed ({exc}): not written "
                         "(fix or remove attributes.kitti)") from None
    return out


def human_fields(box: BoxAnnotation) -> dict | None:
    """The imported human-only fields, if the box still is the box they were drawn for."""
    kitti = kitti_fields(box)
    if "geometry" not in kitti or not np.allclose(kitti["geometry"], geometry_of(box.box), atol=1e-6):
        return None
    return kitti


def to_kitti_object(box: BoxAnnotation, calib: Calibration, image_size: tuple[int, int],
                    occlusion: Callable[[Box3D], int] | None = None) -> KittiObject:
    """Convert a saved box to a KITTI object; raise :class:`NotWritten` saying why it cannot be written.

    Truncation and occlusion: the annotator's (``attributes.truncated``, ``attributes.occluded``),
    else an imported label's while the box is unchanged (its occlusion while the box is kept at all),
    else computed: truncation by projection, occlusion by ``occlusion(box)`` (the scan's rays; 0
    without it)."""
    if box.label is None:
        raise NotWritten(f"box {box.id} has no label: not written (label it, then export again)")
    human = human_fields(box)
    projected = project_box_2d(box.box, calib, image_size)
    if human is not None:
        bbox, truncated = tuple(human["bbox"]), float(human["truncated"])
    elif projected is None:
        raise NotWritten(f"box {box.id} ({box.label}) is outside the camera's view: "
                         "KITTI object labels cover the image")
    else:
        bbox, truncated = projected
    if set_truncated(box.attributes) is not None:
        truncated = set_truncated(box.attributes)
    occluded = set_occluded(box.attributes)
    if occluded is None:
        occluded = kitti_fields(box).get("occluded")  # an imported label's: a human's call, kept
    if occluded is None:
        occluded = occlusion(box.box) if occlusion is not None else 0
    occluded = int(occluded)
    obj = box_to_object(box.box, calib, box.label, bbox=bbox, truncated=truncated, occluded=occluded)
    if human is not None and "alpha" in human:
        # The label's own alpha was computed before its values were rounded to 2 decimals.
        obj = KittiObject(**{**obj.__dict__, "alpha": float(human["alpha"])})
    numbers = [obj.truncated, obj.alpha, *obj.bbox, *obj.dimensions, *obj.location, obj.rotation_y]
    if not all(math.isfinite(v) for v in numbers):  # never a nan or inf in a KITTI file
        raise NotWritten(f"box {box.id} ({box.label}) has no finite KITTI form through this frame's "
                         "calibration: not written")
    return obj
