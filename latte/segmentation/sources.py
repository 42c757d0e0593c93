"""Which segmentation a frame gets: its precomputed masks file, or Mask R-CNN run on its image.

``auto`` (the default) takes the frame's ``instances/<frame>.json`` when it has one and
the model otherwise; ``masks`` and ``maskrcnn`` ask for one source only.  Model results
are cached on disk per frame (inference takes seconds on a CPU), under a folder named
by the weights file and the score threshold, in the same COCO format.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Generic, TypeVar

import numpy as np

from latte.segmentation.base import Instance
from latte.segmentation.coco import write_instances
from latte.segmentation.precomputed import InstancesFileError, instances_path, load_instances
from latte.segmentation.weights import CheckpointError, WeightsUnavailable

MASK_SOURCES = ("auto", "masks", "maskrcnn")  # asked for; an answer says "masks" or "maskrcnn"
T = TypeVar("T")


class SegmentationUnavailable(RuntimeError):
    """This frame cannot be segmented by the source asked for; the message says why and what to do."""


class ModelSlot(Generic[T]):
    """A model loaded on first use and kept; safe across threads.

    A failed load (no weights) is remembered for ``retry_s`` seconds, so that requests
    do not each repeat a slow failure (a download attempt), then tried again (the user
    may have put the file in place meanwhile).
    """

    def __init__(self, loader: Callable[[], T], retry_s: float = 30.0):
        self._loader = loader
        self._retry_s = retry_s
        self._model: T | None = None
        self._failure: tuple[float, Exception] | None = None
        self._lock = threading.Lock()

    def get(self) -> T:
        """The model; raises ``WeightsUnavailable`` or ``CheckpointError`` when it cannot be had."""
        with self._lock:
            if self._model is not None:
                return self._model
            if self._failure is not None and time.monotonic() - self._failure[0] < self._retry_s:
                raise self._failure[1]
            try:
                self._model = self._loader()
            except (WeightsUnavailable, CheckpointError) as exc:
                self._failure = (time.monotonic(), exc)
                raise
            self._failure = None
            return self._model


@dataclass(frozen=True)
class FrameSegmentation:
    instances: list[Instance]
    source: str  # "masks" (the frame's instances file) or "maskrcnn" (the model, run or cached)
    cached: bool = False  # model results read from the disk cache


def resolved_source(sequence_root: Path, frame_id: str, source: str = "auto") -> str:
    """What ``source`` means for this frame: "masks" (its instances file) or "maskrcnn" (the model)."""
    if source not in MASK_SOURCES:
        raise ValueError(f"unknown segmentation source {source!r}: one of {', '.join(MASK_SOURCES)}")
    if source == "masks" or (source == "auto" and instances_path(sequence_root, frame_id).is_file()):
        return "masks"
    return "maskrcnn"


def segment_frame(sequence_root: Path, frame_id: str, image: np.ndarray, source: str = "auto",
                  model: ModelSlot | None = None, cache_dir: Path | None = None) -> FrameSegmentation:
    """Segment one frame, its (H, W, 3) uint8 RGB ``image``, by ``source``.

    ``cache_dir``: a folder for model results, ``<cache_dir>/<model tag>/<frame id>.json``
    (one folder per sequence is the caller's choice).  Raises :class:`SegmentationUnavailable`.
    """
    path = instances_path(sequence_root, frame_id)
    size = (image.shape[1], image.shape[0])
    if resolved_source(sequence_root, frame_id, source) == "masks":
        if not path.is_file():
            raise SegmentationUnavailable(f"this frame has no instance masks file ({path})")
        try:
            return FrameSegmentation(load_instances(path, size), "masks")
        except InstancesFileError as exc:
            raise SegmentationUnavailable(str(exc)) from None
    if model is None:
        raise SegmentationUnavailable(f"this frame has no instance masks file ({path}) and no Mask R-CNN is set up")
    try:
        segmenter = model.get()
    except (WeightsUnavailable, CheckpointError) as exc:
        where = "" if source == "maskrcnn" else f"this frame has no instance masks file ({path}), and "
        raise SegmentationUnavailable(f"{where}{exc}") from None
    cached = cache_dir / segmenter.tag / f"{frame_id}.json" if cache_dir is not None else None
    if cached is not None and cached.is_file():
        try:
            return FrameSegmentation(load_instances(cached, size, segmenter.min_score), "maskrcnn", cached=True)
        except InstancesFileError:
            pass  # a cache file from an older run that does not read: run the model again
    instances = segmenter.segment(image)
    if cached is not None:
        try:
            write_instances(cached, instances, size, f"{frame_id}.png",
                            info={"description": f"Mask R-CNN ({segmenter.tag}) results of frame {frame_id}"})
        except OSError:
            pass  # a read-only cache costs a re-run next time, never the answer
    return FrameSegmentation(instances, "maskrcnn")
