"""A COCO instances file as Mask R-CNN training samples (torchvision's detection target format)."""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

import numpy as np
import torch
from pycocotools.coco import COCO

from latte.dataset import load_image
from latte.segmentation.coco import quiet_pycocotools


class CocoDataError(ValueError):
    """A COCO file or image folder that cannot be trained on; the message names it."""


def load_coco(annotation_file: Path) -> COCO:
    """pycocotools' index of a file, its chatter kept quiet and its errors named."""
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            return COCO(str(annotation_file))
    except (OSError, ValueError, KeyError, TypeError, AssertionError) as exc:
        raise CocoDataError(f"cannot read COCO file {annotation_file}: {exc}") from None


class CocoInstances(torch.utils.data.Dataset):
    """Images and targets ``{boxes (N, 4) x1 y1 x2 y2, labels (N,), masks (N, H, W) uint8, image_id}``.

    Labels are 1..K in the order of the file's category ids (0 is the background);
    :attr:`class_names` lists them with ``"__background__"`` first.  Crowd annotations
    and boxes under a pixel are skipped; at most ``max_instances`` per image (largest
    first, the seed's MAX_GT_INSTANCES).  ``hflip``: flip half the samples (training).
    """

    def __init__(self, images_dir: Path, annotation_file: Path, max_instances: int = 50, hflip: bool = False,
                 class_names: list[str] | None = None):
        self.images_dir = Path(images_dir)
        if not self.images_dir.is_dir():
            raise CocoDataError(f"image folder {self.images_dir} does not exist")
        self.coco = load_coco(annotation_file)
        categories = sorted(self.coco.loadCats(self.coco.getCatIds()), key=lambda c: c["id"])
        names = [c["name"] for c in categories]
        if class_names is not None and list(class_names[1:]) != names:
            raise CocoDataError(f"{annotation_file} has categories {names}, the model {list(class_names[1:])}")
        self.class_names = ["__background__", *names]
        self.label_of = {c["id"]: k + 1 for k, c in enumerate(categories)}
        self.ids = sorted(self.coco.getImgIds())
        if not self.ids:
            raise CocoDataError(f"{annotation_file} has no images")
        self.max_instances = max_instances
        self.hflip = hflip

    def __len__(self) -> int:
        return len(self.ids)

    def image_path(self, index: int) -> Path:
        return self.images_dir / self.coco.loadImgs(self.ids[index])[0]["file_name"]

    def __getitem__(self, index: int):
        image_id = self.ids[index]
        path = self.image_path(index)
        try:
            pixels = load_image(path)
        except OSError as exc:
            raise CocoDataError(f"cannot read image {path}: {exc}") from None
        height, width = pixels.shape[:2]
        anns = [a for a in self.coco.loadAnns(self.coco.getAnnIds(imgIds=image_id))
                if not a.get("iscrowd", 0) and a["bbox"][2] >= 1 and a["bbox"][3] >= 1]
        anns = sorted(anns, key=lambda a: -a.get("area", 0))[: self.max_instances]
        with quiet_pycocotools():
            masks = np.stack([self.coco.annToMask(a) for a in anns]) if anns else np.zeros((0, height, width), np.uint8)
        boxes = np.array([[x, y, x + w, y + h] for x, y, w, h in (a["bbox"] for a in anns)], dtype=np.float32)
        image = torch.from_numpy(pixels.copy()).permute(2, 0, 1).float() / 255.0
        target = {
            "boxes": torch.from_numpy(boxes.reshape(-1, 4)),
            "labels": torch.tensor([self.label_of[a["category_id"]] for a in anns], dtype=torch.int64),
            "masks": torch.from_numpy(masks),
            "image_id": image_id,
        }
        if self.hflip and torch.rand(()) < 0.5:
            image = image.flip(-1)
            target["masks"] = target["masks"].flip(-1)
            b = target["boxes"].clone()
            target["boxes"][:, 0], target["boxes"][:, 2] = width - b[:, 2], width - b[:, 0]
        return image, target


def collate(batch):
    return tuple(zip(*batch, strict=True))
