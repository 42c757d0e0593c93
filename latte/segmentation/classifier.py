"""The seed's second label source: an object's camera crop classified by Inception v3 (ImageNet).

The classifier's top class names ("sports car", "minivan", "trailer truck", "mountain
bike") go through the keyword table word by word, as the seed's ``get_keyword`` does:
the best-ranked of the top ``k`` classes whose words name a class decides.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torchvision.models import Inception_V3_Weights
from torchvision.models.inception import Inception3

from latte.labels.classes import keyword_label
from latte.segmentation.maskrcnn import default_device
from latte.segmentation.weights import (
    CLASSIFIER_WEIGHTS,
    CheckpointError,
    read_weights_file,
    resolve_weights,
    state_dict_in,
)

IMAGENET_CATEGORIES: tuple[str, ...] = tuple(Inception_V3_Weights.IMAGENET1K_V1.meta["categories"])
INPUT_SIZE = 299
_MEAN = torch.tensor([0.485, 0.456, 0.406]).view(1, 3, 1, 1)
_STD = torch.tensor([0.229, 0.224, 0.225]).view(1, 3, 1, 1)


@dataclass(frozen=True)
class CropLabel:
    label: str | None  # the keyword table's class, None when no top class's words match
    score: float  # the classifier's probability of the class that gave the label (0 when none)
    class_name: str | None  # that ImageNet class
    top: tuple[tuple[str, float], ...]  # the top-k (ImageNet class, probability), best first


def build_inception(init_weights: bool = False) -> Inception3:
    """Inception v3 as torchvision builds it for its ImageNet weights (auxiliary head, input transform)."""
    return Inception3(num_classes=len(IMAGENET_CATEGORIES), aux_logits=True, transform_input=True,
                      init_weights=init_weights)


def label_of_predictions(top: list[tuple[str, float]]) -> CropLabel:
    """The keyword table's class of the best-ranked prediction whose words match, with its probability."""
    for name, p in top:
        label = keyword_label(name)
        if label is not None:
            return CropLabel(label, float(p), name, tuple(top))
    return CropLabel(None, 0.0, None, tuple(top))


class CropClassifier:
    """A loaded ImageNet classifier: ``classify(crop)`` gives the crop's class through the keyword table."""

    name = "classifier"

    def __init__(self, model: Inception3, device: torch.device | str | None = None, top_k: int = 5):
        self.device = torch.device(device) if device is not None else default_device()
        self.model = model.to(self.device).eval()
        self.top_k = top_k

    @torch.inference_mode()
    def predict(self, crop: np.ndarray) -> list[tuple[str, float]]:
        """Top-k (ImageNet class, probability) of an (H, W, 3) uint8 RGB crop, resized whole to 299 x 299."""
        if crop.ndim != 3 or crop.shape[2] != 3 or crop.size == 0:
            raise ValueError(f"expected a non-empty (H, W, 3) crop, got {crop.shape}")
        x = torch.from_numpy(np.array(crop)).permute(2, 0, 1)[None].float().div(255.0)
        x = F.interpolate(x, size=(INPUT_SIZE, INPUT_SIZE), mode="bilinear", align_corners=False, antialias=True)
        x = ((x - _MEAN) / _STD).to(self.device)
        probs = torch.softmax(self.model(x), dim=1)[0]
        p, idx = probs.topk(self.top_k)
        return [(IMAGENET_CATEGORIES[int(i)], float(v)) for v, i in zip(p.cpu(), idx.cpu(), strict=True)]

    def classify(self, crop: np.ndarray) -> CropLabel:
        return label_of_predictions(self.predict(crop))


def load_classifier(weights: str | Path | None = None, device: torch.device | str | None = None) -> CropClassifier:
    """Resolve Inception v3 weights like Mask R-CNN's, load them; raise ``WeightsUnavailable``."""
    path = resolve_weights(CLASSIFIER_WEIGHTS, weights)
    state = state_dict_in(read_weights_file(path))
    model = build_inception()
    try:
        model.load_state_dict(state)
    except (RuntimeError, TypeError, AttributeError) as exc:
        raise CheckpointError(f"{path} is not an Inception v3 ImageNet state dict: {str(exc)[:300]}") from None
    return CropClassifier(model, device)
