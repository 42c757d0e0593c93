"""A frame prepared once: its points, their ground labels and ground model, the one-click index.

Everything that works on a frame's points (one-click, placement, tracking, fusion)
starts from :func:`prepare_frame`; the server only caches what it returns.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from latte.dataset import FrameRef, load_points
from latte.ground import GroundConfig, GroundModel, segment_ground
from latte.oneclick import FrameIndex, OneClickConfig
from latte.sensor import SensorModel, measure_sensor


@dataclass(frozen=True, eq=False)
class Frame:
    """``points`` (N, 4) float32 LiDAR frame, ``ground`` (N,) bool, the fitted ``ground_model``,
    and ``index``, the one-click spatial index, built on first use (thread-safe) and kept."""

    points: np.ndarray
    ground: np.ndarray
    ground_model: GroundModel
    oneclick: OneClickConfig = field(default_factory=OneClickConfig)
    sensor: SensorModel | None = None  # the recording's; None: measured on this frame's scan
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    @cached_property
    def _built_index(self) -> FrameIndex:
        return FrameIndex(self.points, self.ground, self.ground_model, self.oneclick, sensor=self.sensor)

    @property
    def index(self) -> FrameIndex:
        with self._lock:  # two first clicks at once build one index
            return self._built_index


def prepare_frame(points: np.ndarray, ground: GroundConfig | None = None,
                  oneclick: OneClickConfig | None = None, sensor: SensorModel | None = None) -> Frame:
    """Remove the ground of (N, 4) float32 ``points`` and wrap them as a :class:`Frame`; ``sensor``:
    the recording's (see :class:`SensorCache`), else the frame's own scan is measured."""
    mask, model = segment_ground(points, ground or GroundConfig())
    return Frame(points, mask, model, oneclick or OneClickConfig(), sensor)


def read_frame(path: Path, ground: GroundConfig | None = None, oneclick: OneClickConfig | None = None,
               sensor: SensorModel | None = None) -> Frame:
    """:func:`prepare_frame` of a KITTI ``.bin`` scan; raises ``DatasetError`` naming a bad file."""
    return prepare_frame(load_points(path), ground, oneclick, sensor)


class SensorCache:
    """Each recording's sensor, measured once on the first of its frames read (its frames come
    from one sensor: their settings do not change from frame to frame); safe across threads."""

    def __init__(self):
        self._lock = threading.Lock()
        self.sensors: dict[str, SensorModel] = {}

    def read(self, ref: FrameRef, ground: GroundConfig | None = None,
             oneclick: OneClickConfig | None = None) -> Frame:
        """:func:`read_frame` of a frame of a recording, with the recording's sensor."""
        points = load_points(ref.velodyne)
        with self._lock:
            sensor = self.sensors.get(ref.sequence_id)
        if sensor is None:
            sensor = measure_sensor(points)
            with self._lock:
                sensor = self.sensors.setdefault(ref.sequence_id, sensor)
        return prepare_frame(points, ground, oneclick, sensor)
