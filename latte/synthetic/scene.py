"""What a synthetic scene is: the sensor, the ground, the objects with their truth."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from latte.calibration import Calibration
from latte.geometry import Box3D

# Detector words for each class: what Mask R-CNN (COCO) would call them.
DETECTOR_WORDS = {"Car": "car", "Van": "car", "Truck": "truck", "Pedestrian": "person", "Cyclist": "bicycle"}
SIZES = {
    "Car": (4.2, 1.75, 1.5),
    "Van": (5.0, 2.0, 2.1),
    "Truck": (9.0, 2.5, 3.2),
    "Pedestrian": (0.6, 0.55, 1.75),
    "Cyclist": (1.8, 0.6, 1.75),
}
GROUND_ID = -1


@dataclass(frozen=True)
class LidarConfig:
    """The simulated sensor."""

    beams: int = 64
    elevation_deg: tuple[float, float] = (2.0, -24.8)
    azimuth_steps: int = 2000
    max_range: float = 80.0
    range_noise: float = 0.015  # m, one sigma
    dropout: float = 0.05
    sensor_height: float = 1.73


@dataclass(frozen=True)
class GroundShape:
    """Ground height ``z(x, y)`` below the sensor: a slope plus a gentle roll."""

    slope: tuple[float, float] = (0.01, -0.005)
    amplitude: float = 0.08
    wavelength: float = 35.0
    base: float = -1.73
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)  # the sensor's (x, y, yaw) on a world-fixed ground

    def z(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        if self.origin != (0.0, 0.0, 0.0):  # the roll stays where it is in the world as the sensor moves
            ox, oy, yaw = self.origin
            c, s = math.cos(yaw), math.sin(yaw)
            x, y = ox + c * x - s * y, oy + s * x + c * y
        k = 2 * np.pi / self.wavelength
        return self.base + self.slope[0] * x + self.slope[1] * y + self.amplitude * np.sin(k * x) * np.cos(k * y)


@dataclass(frozen=True)
class SceneObject:
    """An object of the scene; ``box`` is its bounding box (the truth), LiDAR frame."""

    id: int
    label: str  # a KITTI class, or "Wall" / "Pole" for static clutter
    box: Box3D
    track_id: int | None = None
    reflectance: float = 0.5
    colour: tuple[int, int, int] = (128, 128, 128)

    @property
    def is_object(self) -> bool:
        return self.label in SIZES

    def parts(self) -> list[Box3D]:
        """The solid boxes the object is made of (vehicles: body + cabin; cyclists: bicycle + rider)."""
        b = self.box
        if self.label == "Cyclist":
            # The bicycle (wheels, frame, the rider's legs) the whole length, the rider's body over
            # its middle: a cyclist is narrower at the top than its bicycle is long.
            l, w, h = b.size
            low = 0.55 * h
            return [Box3D((b.center[0], b.center[1], b.bottom_z + low / 2), (l, 0.5 * w, low), b.yaw),
                    Box3D((b.center[0], b.center[1], b.bottom_z + low + (h - low) / 2), (0.35 * l, w, h - low),
                          b.yaw)]
        if self.label not in ("Car", "Van"):
            return [b]
        l, w, h = b.size
        body_h = 0.55 * h
        c, s = math.cos(b.yaw), math.sin(b.yaw)
        body = Box3D((b.center[0], b.center[1], b.bottom_z + 0.15 + (body_h - 0.15) / 2), (l, w, body_h - 0.15), b.yaw)
        shift = -0.1 * l  # the cabin sits a little to the rear
        cabin = Box3D(
            (b.center[0] + c * shift, b.center[1] + s * shift, b.bottom_z + body_h + (h - body_h) / 2),
            (0.55 * l, 0.92 * w, h - body_h),
            b.yaw,
        )
        # Wheels fill the clearance under the body so the box touches the ground.
        wheels = []
        for fx in (0.35, -0.35):
            for fy in (0.4, -0.4):
                dx, dy = fx * l, fy * w
                wheels.append(Box3D(
                    (b.center[0] + c * dx - s * dy, b.center[1] + s * dx + c * dy, b.bottom_z + 0.2),
                    (0.6, 0.25, 0.4), b.yaw,
                ))
        return [body, cabin, *wheels]


@dataclass
class Scene:
    """One frame: points (N, 4) float32, the id each point hit (N,) int32, the image and masks."""

    points: np.ndarray
    point_ids: np.ndarray
    objects: list[SceneObject]
    calibration: Calibration
    image: np.ndarray  # (H, W, 3) uint8 RGB
    masks: dict[int, np.ndarray] = field(default_factory=dict)  # object id -> (H, W) bool
    ground: GroundShape = field(default_factory=GroundShape)

    @property
    def ground_truth(self) -> np.ndarray:
        """Return the (N,) bool mask of points that hit the ground."""
        return self.point_ids == GROUND_ID


def on_ground(ground: GroundShape, label: str, x: float, y: float, yaw: float, size=None) -> Box3D:
    """Return a box of a class's size standing on the ground at (x, y)."""
    l, w, h = size or SIZES[label]
    return Box3D((x, y, float(ground.z(np.array(x), np.array(y))) + h / 2), (l, w, h), yaw)


DEFAULT_LIDAR = LidarConfig()  # frozen: shared defaults
FLAT_GROUND = GroundShape()
