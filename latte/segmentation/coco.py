"""Instances to a COCO instances document (RLE masks), the format of ``instances/<frame>.json``."""

from __future__ import annotations

import json
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
from pycocotools import mask as coco_mask

from latte.atomic import atomic_write
from latte.segmentation.base import Instance


@contextmanager
def quiet_pycocotools() -> Iterator[None]:
    """pycocotools' compiled code predates NumPy 2's ``__array__(copy=...)`` and says so on every call."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        yield


def encode_rle(mask: np.ndarray) -> dict:
    """An (H, W) bool mask as COCO RLE ``{"size": [H, W], "counts": str}`` (JSON-ready)."""
    with quiet_pycocotools():
        rle = coco_mask.encode(np.asfortranarray(mask.astype(np.uint8)))
    return {"size": [int(v) for v in rle["size"]], "counts": rle["counts"].decode("ascii")}


def mask_annotation(ann_id: int, image_id: int, category_id: int, mask: np.ndarray, segmentation,
                    bbox: list[float] | None = None, **extra) -> dict:
    """One COCO annotation of an (H, W) bool ``mask``: its area and, unless given, its pixel bbox
    ``[x, y, w, h]``; ``segmentation`` as polygons or RLE; ``extra`` fields (score, track_id) appended."""
    if bbox is None:
        ys, xs = np.nonzero(mask)
        bbox = [int(xs.min()), int(ys.min()), int(xs.max() - xs.min() + 1), int(ys.max() - ys.min() + 1)]
    return {"id": ann_id, "image_id": image_id, "category_id": category_id, "segmentation": segmentation,
            "area": int(mask.sum()), "bbox": bbox, "iscrowd": 0, **extra}


def instances_to_coco(instances: list[Instance], image_size: tuple[int, int], file_name: str,
                      info: dict | None = None) -> dict:
    """A COCO document of one image of ``(width, height)``: its instances as RLE with score and bbox."""
    width, height = image_size
    names = sorted({inst.class_name for inst in instances})
    cat_ids = {name: k + 1 for k, name in enumerate(names)}
    annotations = []
    for inst in instances:
        if inst.mask.shape != (height, width):
            raise ValueError(f"mask of {inst.mask.shape} for an image of {height} x {width}")
        left, top, right, bottom = inst.box
        annotations.append(mask_annotation(len(annotations) + 1, 1, cat_ids[inst.class_name], inst.mask,
                                           encode_rle(inst.mask), [left, top, right - left, bottom - top],
                                           score=round(float(inst.score), 4)))
    return {
        "info": info or {},
        "images": [{"id": 1, "file_name": file_name, "width": width, "height": height}],
        "annotations": annotations,
        "categories": [{"id": i, "name": n} for n, i in cat_ids.items()],
    }


def write_instances(path: Path, instances: list[Instance], image_size: tuple[int, int], file_name: str,
                    info: dict | None = None) -> None:
    """Write the document atomically (a reader never sees half a file; an interrupted run leaves none)."""
    write_document(path, json.dumps(instances_to_coco(instances, image_size, file_name, info)))


def write_document(path: Path, text: str) -> None:
    """Write a COCO document's JSON text atomically, making its folder where needed."""
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, text.encode())
