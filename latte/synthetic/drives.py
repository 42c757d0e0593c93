"""Sequences: objects moving along paths at 10 Hz, and a street drive with ego motion."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from latte.geometry import Box3D, bev_iou, wrap_angle
from latte.synthetic.lidar import render_scene
from latte.synthetic.scene import DEFAULT_LIDAR, SIZES, GroundShape, LidarConfig, Scene, SceneObject, on_ground
from latte.synthetic.scenes import random_objects


@dataclass(frozen=True)
class Motion:
    """A 2D motion: speed (m/s), acceleration (m/s^2), yaw rate (rad/s)."""

    speed: float
    acceleration: float = 0.0
    yaw_rate: float = 0.0


def _motions(objects: list[SceneObject], rng: np.random.Generator) -> dict[int, Motion]:
    kinds = [Motion(8.0), Motion(6.0, yaw_rate=0.3), Motion(3.0, acceleration=2.0), Motion(10.0, acceleration=-3.0)]
    out = {}
    for k, obj in enumerate(o for o in objects if o.is_object):
        if obj.label in ("Pedestrian",):
            out[obj.id] = Motion(1.4)
        elif obj.label == "Cyclist":
            out[obj.id] = Motion(4.0, yaw_rate=0.1)
        else:
            out[obj.id] = kinds[k % len(kinds)]
    return out


def make_sequence(seed: int = 0, n_frames: int = 10, n_objects: int = 8, dt: float = 0.1,
                  lidar: LidarConfig = DEFAULT_LIDAR, hidden: dict[int, set[int]] | None = None) -> list[Scene]:
    """Return ``n_frames`` scenes at ``dt`` seconds apart with objects moving along their paths.

    ``hidden`` maps a frame index to object ids that leave no points or pixels there
    (as when something passes in front): they stay in the scene's truth.
    """
    rng, ground, frames = sequence_layout(seed, n_frames, n_objects, dt)
    scenes = []
    for frame, placed in enumerate(frames):
        gone = (hidden or {}).get(frame, set())
        scene = render_scene([o for o in placed if o.id not in gone], rng, lidar, ground)
        scene.objects = list(placed)
        scenes.append(scene)
    return scenes


def sequence_layout(seed: int = 0, n_frames: int = 10, n_objects: int = 8, dt: float = 0.1
                    ) -> tuple[np.random.Generator, GroundShape, list[list[SceneObject]]]:
    """:func:`make_sequence`'s objects in every frame, before rendering: ``(rng, ground, frames)``,
    the generator left where rendering goes on drawing.  Nothing drives through the wall or
    through another object: a mover whose path would (the latest first, until no paths cross)
    waits where it is for the whole sequence."""
    rng = np.random.default_rng(seed)
    ground = GroundShape(slope=(float(rng.uniform(-0.015, 0.015)), float(rng.uniform(-0.01, 0.01))))
    objects = random_objects(rng, ground, n_objects)
    motions = _motions(objects, rng)
    while True:
        frames = _paths(objects, motions, ground, n_frames, dt)
        crossing = _crossing(frames, motions)
        if crossing is None:
            return rng, ground, frames
        motions[crossing] = Motion(0.0)


def _paths(objects: list[SceneObject], motions: dict[int, Motion], ground: GroundShape, n_frames: int,
           dt: float) -> list[list[SceneObject]]:
    """Every frame's objects, each moved along its motion."""
    state = {o.id: (o.box.center[0], o.box.center[1], o.box.yaw, motions[o.id].speed) for o in objects
             if o.id in motions}
    frames = []
    for _ in range(n_frames):
        frames.append(objects)
        moved = []
        for obj in objects:
            if obj.id not in state:
                moved.append(obj)
                continue
            x, y, yaw, v = state[obj.id]
            m = motions[obj.id]
            x += v * math.cos(yaw) * dt
            y += v * math.sin(yaw) * dt
            yaw = wrap_angle(yaw + m.yaw_rate * dt)
            v = max(0.0, v + m.acceleration * dt)
            state[obj.id] = (x, y, yaw, v)
            moved.append(replace(obj, box=on_ground(ground, obj.label, x, y, yaw, size=obj.box.size)))
        objects = moved
    return frames


def _crossing(frames: list[list[SceneObject]], motions: dict[int, Motion]) -> int | None:
    """The id of the latest moving object whose box overlaps another's (or the wall) in some frame."""
    crossing = {o.id for placed in frames for i, a in enumerate(placed) for b in placed[i + 1:]
                if bev_iou(a.box, b.box) > 0 for o in (a, b) if motions.get(o.id, Motion(0.0)).speed > 0}
    return max(crossing, default=None)


def _pose(x: float, y: float, yaw: float) -> np.ndarray:
    T = np.eye(4)
    c, s = math.cos(yaw), math.sin(yaw)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:2, 3] = (x, y)
    return T


def street_objects(rng: np.random.Generator, ground: GroundShape, length: float = 110.0) -> list[SceneObject]:
    """A street along +x in the world frame: building fronts on both sides (with gaps), poles,
    parked cars, pedestrians on the pavements and traffic in both directions, including an
    oncoming car at 15 m/s and two cars that pass each other 1.2 m apart (ids of moving objects
    are their track ids; :func:`street_motions` gives their motion)."""
    objects: list[SceneObject] = []

    def add(label: str, x: float, y: float, yaw: float, size=None, **kw) -> None:
        box = on_ground(ground, label, x, y, yaw, size)
        track = len(objects) if label in SIZES else None
        objects.append(SceneObject(len(objects), label, box, track_id=track,
                                   reflectance=float(rng.uniform(0.2, 0.9)),
                                   colour=tuple(int(c) for c in rng.integers(40, 230, size=3)), **kw))

    # Traffic first: the ids 0.. are the movers (see street_motions).
    add("Car", 14.0, -1.8, 0.0)             # ahead in the ego lane, a little faster
    add("Car", 45.0, 1.8, math.pi)          # oncoming at 15 m/s
    add("Car", 4.0, 5.2, 0.0)               # these two pass each other 1.2 m apart
    add("Car", 48.0, 8.15, math.pi, (4.2, 1.75, 1.5))
    add("Pedestrian", 10.0, -9.0, 0.0)
    add("Pedestrian", 30.0, 9.5, math.pi)
    add("Cyclist", 20.0, -5.5, 0.0)
    for k, x in enumerate(np.arange(-6.0, length, 13.0)):  # parked cars along both kerbs
        side = -7.2 if k % 2 == 0 else 11.4
        add("Car" if k % 3 else "Van", float(x + rng.uniform(-1, 1)), side, float(rng.uniform(-0.05, 0.05)))
    x = -20.0
    while x < length:  # building fronts, 4-6 m tall, with gaps between them
        size = (float(rng.uniform(6, 14)), 0.6, float(rng.uniform(4, 6)))
        for y, face, shift in ((-11.0, 0.55, 0.0), (15.0, -0.55, float(rng.uniform(-2, 2)))):
            add("Wall", x + size[0] / 2 + shift, y, 0.0, size)
            for px in np.arange(x + 1.0, x + size[0] - 0.5, 3.0):  # pillars and door frames: a facade's relief
                add("Wall", float(px + shift), y + face, 0.0, (0.4, 0.5, size[2]))
        x += size[0] + float(rng.uniform(2, 5))
    for x in np.arange(-15.0, length, 11.0):
        add("Pole", float(x), -9.8, 0.0, (0.2, 0.2, 4.0))
        add("Pole", float(x + 5.0), 13.6, 0.0, (0.2, 0.2, 4.0))
    return objects


def street_motions() -> dict[int, Motion]:
    """The motion of :func:`street_objects`' movers, by object id."""
    return {0: Motion(9.0), 1: Motion(15.0), 2: Motion(11.0), 3: Motion(10.0),
            4: Motion(1.4), 5: Motion(1.3), 6: Motion(4.5)}


def make_drive(seed: int = 0, n_frames: int = 30, dt: float = 0.1, ego_speed: float = 8.0,
               ego_yaw_rate: float = 0.03, lidar: LidarConfig = DEFAULT_LIDAR) -> tuple[list[Scene], list[np.ndarray]]:
    """A drive down :func:`street_objects`' street: the sensor moves at ``ego_speed`` (m/s), slowly
    turning (``ego_yaw_rate`` rad/s), on flat ground; the traffic moves by :func:`street_motions`.

    Returns the scenes (points and truth boxes in each frame's own LiDAR frame, no OXTS) and
    the true ``T_world_velo`` (4 x 4) of each frame; the world is the first frame's LiDAR frame.
    """
    from latte.tracking.ego import transform_box

    rng = np.random.default_rng(seed)
    # Level on the whole, with a gentle roll fixed in the world (a perfectly flat ground would show
    # the same rings in every scan, as no real road does).
    ground = GroundShape(slope=(0.0, 0.0), amplitude=0.06, wavelength=9.0, base=-lidar.sensor_height)
    world = street_objects(rng, ground)
    motions = street_motions()
    ex = ey = eyaw = 0.0
    scenes, poses = [], []
    for _ in range(n_frames):
        pose = _pose(ex, ey, eyaw)
        to_velo = np.linalg.inv(pose)
        here = [replace(o, box=transform_box(o.box, to_velo)) for o in world]
        scenes.append(render_scene(here, rng, lidar, replace(ground, origin=(ex, ey, eyaw))))
        poses.append(pose)
        moved = []
        for obj in world:
            m = motions.get(obj.id)
            if m is None:
                moved.append(obj)
                continue
            c = obj.box.center
            heading = obj.box.yaw
            moved.append(replace(obj, box=Box3D((c[0] + m.speed * math.cos(heading) * dt,
                                                 c[1] + m.speed * math.sin(heading) * dt, c[2]),
                                                obj.box.size, wrap_angle(heading + m.yaw_rate * dt))))
        world = moved
        ex += ego_speed * math.cos(eyaw) * dt
        ey += ego_speed * math.sin(eyaw) * dt
        eyaw += ego_yaw_rate * dt
    return scenes, poses
