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
    _lock: threading.Lock = field(default_factory=threading.Lock)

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
    """Keep the ``capacity`` most recently used frames; safe across request threads."""

    def __init__(self, capacity: int = 8):
        self.capacity = max(1, capacity)
        self._frames: OrderedDict[tuple[str, str], LoadedFrame] = OrderedDict()
        self._lock = threading.Lock()

    def get(self, ref: FrameRef) -> LoadedFrame:
        key = (ref.sequence_id, ref.frame_id)
        with self._lock:
            if key in self._frames:
                self._frames.move_to_end(key)
                return self._frames[key]
        frame = load_frame(ref)  # outside the lock: other frames stay served meanwhile
        with self._lock:
            self._frames[key] = frame
            self._frames.move_to_end(key)
            while len(self._frames) > self.capacity:
                self._frames.popitem(last=False)
        return frame
