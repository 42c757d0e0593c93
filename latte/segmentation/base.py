"""What every segmentation source answers: instances with a mask, a class word and a score."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

DEFAULT_MIN_SCORE = 0.85  # detections below this score are dropped: the seed's DETECTION_MIN_CONFIDENCE


@dataclass(frozen=True, eq=False)
class Instance:
    """One detected object: ``mask`` (H, W) bool, the detector's class word, score in [0, 1],
    and its 2D box ``(left, top, right, bottom)`` in pixels."""

    mask: np.ndarray
    class_name: str
    score: float
    box: tuple[float, float, float, float]


class Segmenter(Protocol):
    """Image in, instances out."""

    def segment(self, image: np.ndarray) -> list[Instance]:
        """Segment an (H, W, 3) uint8 RGB image."""
        ...


def box_of(mask: np.ndarray) -> tuple[float, float, float, float]:
    """Return the (left, top, right, bottom) pixel box of a non-empty (H, W) mask."""
    ys, xs = np.nonzero(mask)
    return float(xs.min()), float(ys.min()), float(xs.max() + 1), float(ys.max() + 1)
