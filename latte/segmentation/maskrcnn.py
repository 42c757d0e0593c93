"""torchvision's Mask R-CNN (``maskrcnn_resnet50_fpn``) as a :class:`Segmenter`.

Weights files are read in two forms:

- torchvision's own state dict (``maskrcnn_resnet50_fpn_coco-bf2d0c1e.pth``): the 91 COCO
  categories, torchvision's default image sizes and anchors;
- a LATTE checkpoint, ``{"format": "latte-maskrcnn", "model": state_dict, "class_names": [...],
  "config": {...}}``, as the retraining tools write it: its own class names (index 0 the
  background) and the sizes and anchors it was trained with.  A torchvision-references
  checkpoint (``{"model": ..., "optimizer": ...}``) of the COCO classes reads too.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np
import torch
from torch import nn
from torchvision.models.detection import MaskRCNN, MaskRCNN_ResNet50_FPN_Weights
from torchvision.models.detection.anchor_utils import AnchorGenerator
from torchvision.models.detection.backbone_utils import resnet_fpn_backbone
from torchvision.ops.misc import FrozenBatchNorm2d

from latte.atomic import atomic_writer
from latte.segmentation.base import DEFAULT_MIN_SCORE, Instance
from latte.segmentation.weights import (
    MASKRCNN_WEIGHTS,
    CheckpointError,
    describe,
    read_weights_file,
    resolve_weights,
    state_dict_in,
)

CHECKPOINT_FORMAT = "latte-maskrcnn"
COCO_CATEGORIES: tuple[str, ...] = tuple(MaskRCNN_ResNet50_FPN_Weights.COCO_V1.meta["categories"])
NOT_A_CLASS = {"__background__", "N/A"}  # COCO's index 0 and its unused ids


@dataclass(frozen=True)
class MaskRCNNConfig:
    """The architecture knobs a checkpoint must be rebuilt with (torchvision's defaults here)."""

    min_size: int = 800
    max_size: int = 1333
    anchor_sizes: tuple[int, ...] = (32, 64, 128, 256, 512)  # one size per FPN level
    box_batch_size_per_image: int = 512  # RoIs sampled per image in training
    box_detections_per_img: int = 100
    box_positive_fraction: float = 0.25  # share of positive RoIs sampled in training
    box_nms_thresh: float = 0.5  # detections overlapping more than this are suppressed
    rpn_pre_nms_top_n_train: int = 2000
    rpn_pre_nms_top_n_test: int = 1000
    rpn_post_nms_top_n_train: int = 2000
    rpn_post_nms_top_n_test: int = 1000
    frozen_batchnorm: bool = True  # torchvision's choice for any pretrained start; False trains BatchNorm
    batchnorm_eps: float = 1e-5  # torchvision's COCO weights were trained with 0.0

    def to_json(self) -> dict:
        return {**asdict(self), "anchor_sizes": list(self.anchor_sizes)}

    @classmethod
    def from_json(cls, data: dict | None) -> MaskRCNNConfig:
        data = dict(data or {})
        known = {f.name for f in fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise CheckpointError(f"unknown Mask R-CNN settings in checkpoint: {sorted(unknown)}")
        if "anchor_sizes" in data:
            data["anchor_sizes"] = tuple(int(s) for s in data["anchor_sizes"])
        return cls(**data)


def build_maskrcnn(class_names: list[str] | tuple[str, ...], config: MaskRCNNConfig = MaskRCNNConfig(),
                   weights_backbone=None, trainable_backbone_layers: int | None = None) -> MaskRCNN:
    """Build ``maskrcnn_resnet50_fpn``'s network for ``class_names`` (index 0: background).

    The same modules as torchvision's builder, with the norm layer, its eps and the
    anchors taken from ``config`` so that any checkpoint rebuilds exactly.
    ``weights_backbone``: torchvision ``ResNet50_Weights`` for an ImageNet start, or None.
    ``trainable_backbone_layers``: 0-5 ResNet stages left trainable (torchvision's default 3).
    """
    if len(config.anchor_sizes) != 5:
        raise ValueError("anchor_sizes needs one size per FPN level (5)")
    norm_layer = FrozenBatchNorm2d if config.frozen_batchnorm else nn.BatchNorm2d
    if trainable_backbone_layers is None:
        trainable_backbone_layers = 3 if config.frozen_batchnorm else 5
    backbone = resnet_fpn_backbone(backbone_name="resnet50", weights=weights_backbone, norm_layer=norm_layer,
                                   trainable_layers=int(trainable_backbone_layers))
    anchors = AnchorGenerator(sizes=tuple((int(s),) for s in config.anchor_sizes),
                              aspect_ratios=((0.5, 1.0, 2.0),) * 5)
    model = MaskRCNN(backbone, num_classes=len(class_names), min_size=config.min_size, max_size=config.max_size,
                     rpn_anchor_generator=anchors, box_batch_size_per_image=config.box_batch_size_per_image,
                     box_detections_per_img=config.box_detections_per_img,
                     box_positive_fraction=config.box_positive_fraction, box_nms_thresh=config.box_nms_thresh,
                     rpn_pre_nms_top_n_train=config.rpn_pre_nms_top_n_train,
                     rpn_pre_nms_top_n_test=config.rpn_pre_nms_top_n_test,
                     rpn_post_nms_top_n_train=config.rpn_post_nms_top_n_train,
                     rpn_post_nms_top_n_test=config.rpn_post_nms_top_n_test)
    for module in model.modules():
        if isinstance(module, FrozenBatchNorm2d | nn.BatchNorm2d):
            module.eps = config.batchnorm_eps
    return model


def save_checkpoint(path: Path | str, model: MaskRCNN, class_names, config: MaskRCNNConfig, **extra) -> Path:
    """Write a LATTE checkpoint atomically (temporary file, fsync, rename); ``extra``: optimizer state..."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {"format": CHECKPOINT_FORMAT, "model": model.state_dict(), "class_names": list(class_names),
               "config": config.to_json(), **extra}
    with atomic_writer(path) as handle:
        torch.save(payload, handle)
    return path


def read_checkpoint(path: Path | str) -> tuple[dict, tuple[str, ...], MaskRCNNConfig, dict]:
    """Return (state dict, class names, config, the whole file's dict) of a weights file."""
    data = read_weights_file(path)
    state = state_dict_in(data)
    key = "roi_heads.box_predictor.cls_score.weight"
    if key not in state:
        raise CheckpointError(f"{path} is not a Mask R-CNN (ResNet-50 FPN) state dict: it has no {key}")
    n_classes = int(state[key].shape[0])
    names = data.get("class_names")
    if names is None:
        if n_classes != len(COCO_CATEGORIES):
            raise CheckpointError(f"{path} has {n_classes} classes and no class names; "
                                  "only the 91 COCO classes are known without them")
        names = COCO_CATEGORIES
    config = data.get("config")
    if config is None:  # torchvision's own weights: its sizes, anchors and frozen norm with eps 0
        config = {"batchnorm_eps": 0.0}
    if len(names) != n_classes:
        raise CheckpointError(f"{path} names {len(names)} classes for a model of {n_classes}")
    return state, tuple(str(n) for n in names), MaskRCNNConfig.from_json(config), data


def default_device() -> torch.device:
    return torch.device("cuda" if torch.cuda.is_available() else "cpu")


class MaskRCNNSegmenter:
    """A loaded Mask R-CNN: ``segment(image)`` gives instances at or above ``min_score``."""

    name = "maskrcnn"

    def __init__(self, model: MaskRCNN, class_names, min_score: float = DEFAULT_MIN_SCORE,
                 device: torch.device | str | None = None, tag: str = "maskrcnn"):
        self.device = torch.device(device) if device is not None else default_device()
        self.model = model.to(self.device).eval()
        self.class_names = tuple(class_names)
        self.min_score = float(min_score)
        self.weights_tag = tag

    @property
    def tag(self) -> str:
        """Names this model and its score threshold, in result caches."""
        return f"{self.weights_tag}-s{self.min_score:g}"

    @torch.inference_mode()
    def segment(self, image: np.ndarray) -> list[Instance]:
        """Segment an (H, W, 3) uint8 RGB image; masks are the model's mask probabilities > 0.5."""
        if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
            raise ValueError(f"expected an (H, W, 3) uint8 image, got {image.shape} {image.dtype}")
        tensor = torch.from_numpy(np.array(image))  # a copy: images from PIL are read-only
        tensor = tensor.to(self.device).permute(2, 0, 1).float() / 255.0
        out = self.model([tensor])[0]
        keep = out["scores"] >= self.min_score
        boxes, labels = out["boxes"][keep].cpu().numpy(), out["labels"][keep].cpu().numpy()
        scores, masks = out["scores"][keep].cpu().numpy(), (out["masks"][keep, 0] > 0.5).cpu().numpy()
        instances = []
        for box, label, score, mask in zip(boxes, labels, scores, masks, strict=True):
            name = self.class_names[int(label)]
            if name in NOT_A_CLASS or not mask.any():
                continue
            instances.append(Instance(mask, name, float(score), tuple(float(v) for v in box)))
        return instances


def load_maskrcnn(weights: str | Path | None = None, min_score: float = DEFAULT_MIN_SCORE,
                  device: torch.device | str | None = None) -> MaskRCNNSegmenter:
    """Resolve the weights (see :mod:`latte.segmentation.weights`), build the model and load them.

    Raises ``WeightsUnavailable`` (no file) or :class:`CheckpointError` (a file that does not fit).
    """
    path = resolve_weights(MASKRCNN_WEIGHTS, weights)
    state, names, config, _ = read_checkpoint(path)
    model = build_maskrcnn(names, config)
    try:
        model.load_state_dict(state)
    except RuntimeError as exc:
        raise CheckpointError(f"{path} does not fit maskrcnn_resnet50_fpn: {str(exc)[:300]}") from None
    return MaskRCNNSegmenter(model, names, min_score, device, tag=describe(path))
