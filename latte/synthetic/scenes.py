"""Random single scenes: objects of every class placed apart on a rolling ground."""

from __future__ import annotations

import math

import numpy as np

from latte.geometry import Box3D, bev_iou
from latte.synthetic.lidar import render_scene
from latte.synthetic.scene import DEFAULT_LIDAR, GroundShape, LidarConfig, Scene, SceneObject, on_ground


def random_objects(rng: np.random.Generator, ground: GroundShape, n_objects: int = 8,
                   sizes: dict[str, tuple[float, float, float]] | None = None) -> list[SceneObject]:
    """Place vehicles, pedestrians and cyclists in free space, plus walls and poles.  ``sizes``: the
    classes' sizes (l, w, h) where they are not :data:`~latte.synthetic.scene.SIZES`' (a city whose
    cars are not KITTI's)."""
    objects: list[SceneObject] = []
    labels = ["Car", "Car", "Car", "Van", "Truck", "Pedestrian", "Pedestrian", "Cyclist"]
    footprints: list[Box3D] = []
    next_id = 0
    attempts = 0
    # Clutter: a wall along one side of the road (no object stands in it) and two poles.
    wall = on_ground(ground, "Wall", 10.0, -12.0, 0.0, size=(30.0, 0.3, 2.5))
    while len(objects) < n_objects and attempts < 500:
        attempts += 1
        label = labels[len(objects) % len(labels)]
        r = rng.uniform(6, 40)
        # Most objects in front, where the camera sees them too.
        az = rng.uniform(-0.6, 0.6) if rng.random() < 0.75 else rng.uniform(-np.pi, np.pi)
        x, y = r * math.cos(az), r * math.sin(az)
        yaw = rng.uniform(-np.pi, np.pi)
        box = on_ground(ground, label, x, y, yaw, size=(sizes or {}).get(label))
        grown = Box3D(box.center, (box.size[0] + 1.5, box.size[1] + 1.5, box.size[2]), box.yaw)
        if any(_overlap(grown, f) for f in footprints) or bev_iou(box, wall) > 0 or math.hypot(x, y) < 4:
            continue
        footprints.append(grown)
        colour = tuple(int(c) for c in rng.integers(40, 230, size=3))
        objects.append(SceneObject(next_id, label, box, track_id=next_id, reflectance=float(rng.uniform(0.2, 0.9)),
                                   colour=colour))
        next_id += 1
    objects.append(SceneObject(next_id, "Wall", wall, colour=(170, 160, 150)))
    for k, (px, py) in enumerate([(14.0, 8.5), (-9.0, -7.5)]):
        pole = on_ground(ground, "Pole", px, py, 0.0, size=(0.2, 0.2, 4.0))
        if not any(_overlap(pole, f) for f in footprints):
            objects.append(SceneObject(next_id + 1 + k, "Pole", pole, colour=(90, 90, 90)))
    return objects


def _overlap(a: Box3D, b: Box3D) -> bool:
    return bev_iou(a, b) > 0 or np.hypot(a.center[0] - b.center[0], a.center[1] - b.center[1]) < 1.0


def make_scene(seed: int = 0, n_objects: int = 8, lidar: LidarConfig = DEFAULT_LIDAR,
               sizes: dict[str, tuple[float, float, float]] | None = None) -> Scene:
    """Return one random scene (deterministic for a seed); ``sizes``: see :func:`random_objects`."""
    rng = np.random.default_rng(seed)
    ground = GroundShape(slope=(float(rng.uniform(-0.015, 0.015)), float(rng.uniform(-0.01, 0.01))))
    return render_scene(random_objects(rng, ground, n_objects, sizes), rng, lidar, ground)
