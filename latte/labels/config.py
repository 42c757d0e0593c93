"""The class configuration beyond the class table: each class's free flags (:mod:`latte.labels.attributes`)
and the point label set (:mod:`latte.point_labels`: SemanticKITTI's by default), as the settings'
``[classes]`` group sets them."""

from __future__ import annotations

from dataclasses import dataclass, field

from latte.labels.attributes import DEFAULT_FLAGS
from latte.point_labels import CLASS_LABELS, LABEL_SET, PAINT_LABELS, ROAD, LabelSet


def _semantic_kitti() -> dict[int, tuple[str, tuple[int, int, int]]]:
    return dict(LABEL_SET)


@dataclass(frozen=True)
class LabelConfig:
    """``attributes``: each class's free flags; ``point_labels``: the point label set, id -> (name, RGB
    colour), SemanticKITTI's by default (a set given replaces it whole, 0 its unlabeled); ``class_labels``:
    each box class's label id (0: its points stay unlabeled); ``ground_label``: the ground's."""

    attributes: dict[str, tuple[str, ...]] = field(default_factory=lambda: dict(DEFAULT_FLAGS))
    point_labels: dict[int, tuple[str, tuple[int, int, int]]] = field(default_factory=_semantic_kitti)
    class_labels: dict[str, int] = field(default_factory=lambda: dict(CLASS_LABELS))
    ground_label: int = ROAD

    def check(self) -> None:
        """Raise ValueError where the ids do not fit together (the settings check them once all are read)."""
        if 0 not in self.point_labels:
            raise ValueError("the point label set needs an id 0 (unlabeled)")
        known = set(self.point_labels)
        missing = sorted({v for v in self.class_labels.values() if v not in known} | (
            {self.ground_label} - known))
        if missing:
            raise ValueError(f"label ids {missing[:5]} are not in the point label set "
                             "(set class_labels and ground_label to ids of point_labels)")

    @property
    def label_set(self) -> LabelSet:
        """The set as :mod:`latte.point_labels` takes it (SemanticKITTI's: its 19 classes to paint with)."""
        paint = PAINT_LABELS if self.point_labels == LABEL_SET else tuple(sorted(self.point_labels))
        return LabelSet(dict(self.point_labels), paint, dict(self.class_labels), self.ground_label)
