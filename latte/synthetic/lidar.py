"""The synthetic spinning LiDAR: rays cast against the ground and the objects' boxes."""

from __future__ import annotations

import numpy as np

from latte.calibration import Calibration
from latte.geometry import Box3D
from latte.synthetic.camera import kitti_like_calibration, render_camera
from latte.synthetic.scene import (
    DEFAULT_LIDAR,
    FLAT_GROUND,
    GROUND_ID,
    GroundShape,
    LidarConfig,
    Scene,
    SceneObject,
)


def ray_directions(config: LidarConfig) -> np.ndarray:
    """Return the (B * A, 3) unit ray directions of one sweep, beam-major."""
    hi, lo = config.elevation_deg
    elevation = np.radians(np.linspace(hi, lo, config.beams))
    azimuth = np.linspace(-np.pi, np.pi, config.azimuth_steps, endpoint=False)
    el, az = np.meshgrid(elevation, azimuth, indexing="ij")
    return np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], axis=-1).reshape(-1, 3)


def _ray_box(directions: np.ndarray, box: Box3D) -> np.ndarray:
    """Return the distance (R,) along each ray from the origin to the box, inf on a miss."""
    rot = box.rotation()
    origin = -np.asarray(box.center) @ rot  # the sensor in box coordinates
    d = directions @ rot
    half = np.asarray(box.size) / 2
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (-half - origin) / d
        t2 = (half - origin) / d
    t_near = np.nanmax(np.minimum(t1, t2), axis=1)
    t_far = np.nanmin(np.maximum(t1, t2), axis=1)
    hit = (t_near <= t_far) & (t_far > 0) & (t_near > 0.5)
    return np.where(hit, t_near, np.inf)


def _ray_ground(directions: np.ndarray, ground: GroundShape, max_range: float) -> np.ndarray:
    """Return the distance (R,) along each ray to the ground surface, inf when it does not hit."""
    dz = directions[:, 2]
    t = np.full(len(directions), np.inf)
    down = dz < -1e-3
    dd = directions[down]
    tt = ground.base / dd[:, 2]
    for _ in range(8):  # fixed point of t * dz = z(t dx, t dy): the ground is nearly flat
        tt = ground.z(tt * dd[:, 0], tt * dd[:, 1]) / dd[:, 2]
    tt = np.where((tt > 0) & (tt < max_range * 1.5), tt, np.inf)
    t[down] = tt
    return t


def render_scene(
    objects: list[SceneObject], rng: np.random.Generator, lidar: LidarConfig = DEFAULT_LIDAR,
    ground: GroundShape = FLAT_GROUND, calibration: Calibration | None = None,
) -> Scene:
    """Ray-cast and render a scene of ``objects``; ``rng`` draws the noise and dropouts."""
    calibration = calibration or kitti_like_calibration()
    directions = ray_directions(lidar)
    best = _ray_ground(directions, ground, lidar.max_range)
    hit_id = np.full(len(directions), GROUND_ID, dtype=np.int32)
    for obj in objects:
        for part in obj.parts():
            t = _ray_box(directions, part)
            closer = t < best
            best[closer] = t[closer]
            hit_id[closer] = obj.id
    # Every ray draws its dropout and noises whatever it hits, so that a change to one object (or one
    # frame) leaves the other objects' points (and the later frames' noise) as they were.
    keep = np.isfinite(best) & (best < lidar.max_range) & (rng.random(len(best)) >= lidar.dropout)
    rng_noise = rng.normal(0.0, lidar.range_noise, size=len(best))
    reflect_noise = rng.normal(0.0, 0.05, size=len(best))[keep]
    t = best[keep] + rng_noise[keep]
    xyz = directions[keep] * t[:, None]
    ids = hit_id[keep]
    reflect = np.full(len(ids), 0.25, dtype=np.float64)
    for obj in objects:
        reflect[ids == obj.id] = obj.reflectance
    reflect = np.clip(reflect + reflect_noise, 0, 1)
    points = np.column_stack([xyz, reflect]).astype(np.float32)
    image, masks = render_camera(objects, calibration, ground)
    return Scene(points, ids, list(objects), calibration, image, masks, ground)
