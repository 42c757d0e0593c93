"""An LRU cache of loaded frames: points, their wire bytes, ground mask and spatial index."""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np

from latte.dataset import FrameRef, load_points
from latte.ground import GroundModel, segment_ground
from latte.oneclick import FrameIndex


@dataclass
class LoadedFrame:
    """A frame computed once: points (N, 4) float32, ground (N,) bool and their wire bytes."""

    ref: FrameRef
    points: np.ndarray
    ground: np.ndarray
    ground_model: GroundModel
    points_bytes: bytes
    ground_bytes: bytes
    _index: FrameIndex | None = None
    fusion: dict = field(default_factory=dict)  # "masks" / "maskrcnn" -> FrameFusion, once asked for
    _lock: threading.Lock = field(default_factory=threading.Lock)
    fusion_lock: threading.Lock = field(default_factory=threading.Lock)  # one segmentation of a frame at a time

    @property
    def index(self) -> FrameIndex:
        """The spatial index, built on first use (one-click) and kept."""
        with self._lock:
            if self._index is None:
                self._index = FrameIndex(self.points, self.ground, self.ground_model)
            return self._index


def load_frame(ref: FrameRef) -> LoadedFrame:
    """Read and prepare a frame; raises ``DatasetError`` naming a bad file."""
    points = load_points(ref.velodyne)
    ground, model = segment_ground(points)
    return LoadedFrame(
        ref=ref,
        points=points,
        ground=ground,
        ground_model=model,
        points_bytes=np.ascontiguousarray(points, dtype="<f4").tobytes(),
        ground_bytes=ground.astype(np.uint8).tobytes(),
    )


class FrameCache:
    """Keep the ``capacity`` most recently used frames; safe across request threads.

    Two requests for a frame not yet loaded wait for one load, not two.
    """

    def __init__(self, capacity: int = 8):
        self.capacity = max(1, capacity)
        self._frames: OrderedDict[tuple[str, str], LoadedFrame] = OrderedDict()
        self._loading: dict[tuple[str, str], threading.Lock] = {}
        self._lock = threading.Lock()
        self.loads = 0

    def _cached(self, key: tuple[str, str]) -> LoadedFrame | None:
        frame = self._frames.get(key)
        if frame is not None:
            self._frames.move_to_end(key)
        return frame

    def get(self, ref: FrameRef) -> LoadedFrame:
        key = (ref.sequence_id, ref.frame_id)
        with self._lock:
            frame = self._cached(key)
            if frame is not None:
                return frame
            loading = self._loading.setdefault(key, threading.Lock())
        with loading:  # other frames stay served meanwhile
            with self._lock:
                frame = self._cached(key)
            if frame is not None:
                return frame
            try:
                frame = load_frame(ref)
                with self._lock:
                    self.loads += 1
                    self._frames[key] = frame
                    while len(self._frames) > self.capacity:
                        self._frames.popitem(last=False)
            finally:
                with self._lock:
                    self._loading.pop(key, None)
        return frame
