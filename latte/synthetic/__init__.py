"""Synthetic LiDAR + camera scenes and sequences with exact truth.

A 64-beam spinning LiDAR (HDL-64E-like elevation angles from +2.0 to -24.8
degrees, range noise, dropouts) is ray-cast against a gently sloped and rolling
ground, vehicles built from a body and a cabin box, pedestrians, cyclists, walls
and poles.  A camera with a KITTI-like calibration renders the same objects
(with a depth buffer), which gives each object's exact instance mask.  Every
point knows what it hit, so ground removal and clustering can be scored exactly.

Frames: the LiDAR sits at the origin of its frame, ``sensor_height`` above the
ground below it; objects stand on the ground.  Sequences move objects along
paths (constant velocity, turning, accelerating, braking) at 10 Hz.

:mod:`~latte.synthetic.scene` (what a scene is), :mod:`~latte.synthetic.lidar` (the sensor),
:mod:`~latte.synthetic.camera` (the camera and its masks), :mod:`~latte.synthetic.scenes` (random
scenes), :mod:`~latte.synthetic.drives` (moving objects, a street drive) and
:mod:`~latte.synthetic.writer` (recordings on disk).
"""

from latte.synthetic.camera import FACES, kitti_like_calibration, render_camera
from latte.synthetic.drives import Motion, make_drive, make_sequence, sequence_layout, street_motions, street_objects
from latte.synthetic.lidar import ray_directions, render_scene
from latte.synthetic.scene import (
    DETECTOR_WORDS,
    GROUND_ID,
    SIZES,
    GroundShape,
    LidarConfig,
    Scene,
    SceneObject,
    on_ground,
)
from latte.synthetic.scenes import make_scene, random_objects
from latte.synthetic.writer import write_raw_sequence

__all__ = [
    "DETECTOR_WORDS",
    "FACES",
    "GROUND_ID",
    "GroundShape",
    "LidarConfig",
    "Motion",
    "SIZES",
    "Scene",
    "SceneObject",
    "kitti_like_calibration",
    "make_drive",
    "make_scene",
    "make_sequence",
    "on_ground",
    "random_objects",
    "ray_directions",
    "render_camera",
    "render_scene",
    "sequence_layout",
    "street_motions",
    "street_objects",
    "write_raw_sequence",
]
