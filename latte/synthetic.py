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
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import cv2
import numpy as np

from latte.calibration import KITTI_IMAGE_SIZE, Calibration
from latte.geometry import Box3D, bev_iou, wrap_angle
from latte.segmentation.coco import mask_annotation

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


def kitti_like_calibration() -> Calibration:
    """Return a calibration shaped like KITTI's (camera 0.27 m ahead of and 0.08 m below the LiDAR)."""
    P2 = np.array([[721.5, 0.0, 609.6, 44.9], [0.0, 721.5, 172.9, 0.2], [0.0, 0.0, 1.0, 0.003]])
    T = np.array([[0.0, -1.0, 0.0, 0.0], [0.0, 0.0, -1.0, -0.08], [1.0, 0.0, 0.0, -0.27], [0.0, 0.0, 0.0, 1.0]])
    return Calibration(P2=P2, R0_rect=np.eye(3), T_cam_velo=T, image_size=KITTI_IMAGE_SIZE)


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


def on_ground(ground: GroundShape, label: str, x: float, y: float, yaw: float, size=None) -> Box3D:
    """Return a box of a class's size standing on the ground at (x, y)."""
    l, w, h = size or SIZES[label]
    return Box3D((x, y, float(ground.z(np.array(x), np.array(y))) + h / 2), (l, w, h), yaw)


def render_scene(
    objects: list[SceneObject], rng: np.random.Generator, lidar: LidarConfig = LidarConfig(),
    ground: GroundShape = GroundShape(), calibration: Calibration | None = None,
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


def _clip_near(polygon: np.ndarray, near: float = 0.5) -> np.ndarray:
    """Clip a convex (K, 3) polygon in camera coordinates to depth >= ``near`` (one Sutherland-Hodgman pass)."""
    out = []
    for i in range(len(polygon)):
        a, b = polygon[i], polygon[(i + 1) % len(polygon)]
        if a[2] >= near:
            out.append(a)
        if (a[2] - near) * (b[2] - near) < 0:
            out.append(a + (near - a[2]) / (b[2] - a[2]) * (b - a))
    return np.array(out)


FACES = ([0, 1, 2, 3], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7])  # of Box3D.corners()


def render_camera(
    objects: list[SceneObject], calibration: Calibration, ground: GroundShape
) -> tuple[np.ndarray, dict[int, np.ndarray]]:
    """Render the camera image (H, W, 3) uint8 RGB and each object's visible mask (H, W) bool."""
    width, height = calibration.image_size or KITTI_IMAGE_SIZE
    image = np.zeros((height, width, 3), dtype=np.uint8)
    rows = np.linspace(0, 1, height)[:, None]
    horizon = int(calibration.P2[1, 2])
    sky = (np.array([150, 190, 235]) * (1 - 0.3 * rows)).astype(np.uint8)
    road = (np.array([95, 95, 100]) + 40 * rows).astype(np.uint8)
    image[:] = np.where(np.arange(height)[:, None] < horizon, sky, road)[:, None, :]
    owner = np.full((height, width), -1, dtype=np.int32)
    # A depth buffer: each face's pixels take the depth of its plane there, the nearest wins.  (A
    # painter's order by object centre drew a 30 m wall, whose centre is near, over the cars
    # standing in front of it.)
    nearest = np.full((height, width), np.inf)
    m_inv, p4 = np.linalg.inv(calibration.P2[:, :3]), calibration.P2[:, 3]
    for obj in objects:
        for part in obj.parts():
            rect = calibration.velo_to_rect(part.corners())
            for k, face in enumerate(FACES):
                polygon = _clip_near(rect[face])
                if len(polygon) < 3:
                    continue
                normal = np.cross(polygon[1] - polygon[0], polygon[2] - polygon[0])
                uv, _ = calibration.project_rect(polygon)
                poly = np.round(uv).astype(np.int32)
                x0, y0 = np.maximum(poly.min(axis=0), 0)
                x1, y1 = np.minimum(poly.max(axis=0), (width - 1, height - 1))
                if x0 > x1 or y0 > y1 or not np.any(normal):
                    continue
                tile = np.zeros((y1 - y0 + 1, x1 - x0 + 1), dtype=np.uint8)
                cv2.fillConvexPoly(tile, poly - (x0, y0), 1)
                # The plane n.X = n.X0 met by each pixel's ray X = M^-1 (w (u, v, 1) - p4): its depth w - p4_z.
                a = normal @ m_inv
                u, v = np.meshgrid(np.arange(x0, x1 + 1), np.arange(y0, y1 + 1))
                with np.errstate(divide="ignore", invalid="ignore"):
                    depth = (normal @ polygon[0] + a @ p4) / (a[0] * u + a[1] * v + a[2]) - p4[2]
                window = (slice(y0, y1 + 1), slice(x0, x1 + 1))
                win = tile.astype(bool) & (depth > 0) & (depth < nearest[window])
                nearest[window][win] = depth[win]
                owner[window][win] = int(obj.id)
                shade = 0.7 + 0.15 * (k % 3)
                image[window][win] = tuple(int(c * shade) for c in obj.colour)
    masks = {o.id: owner == o.id for o in objects if o.is_object and np.any(owner == o.id)}
    return image, masks


def random_objects(rng: np.random.Generator, ground: GroundShape, n_objects: int = 8) -> list[SceneObject]:
    """Place vehicles, pedestrians and cyclists in free space, plus walls and poles."""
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
        box = on_ground(ground, label, x, y, yaw)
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


def make_scene(seed: int = 0, n_objects: int = 8, lidar: LidarConfig = LidarConfig()) -> Scene:
    """Return one random scene (deterministic for a seed)."""
    rng = np.random.default_rng(seed)
    ground = GroundShape(slope=(float(rng.uniform(-0.015, 0.015)), float(rng.uniform(-0.01, 0.01))))
    return render_scene(random_objects(rng, ground, n_objects), rng, lidar, ground)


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
                  lidar: LidarConfig = LidarConfig(), hidden: dict[int, set[int]] | None = None) -> list[Scene]:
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


def _coco_instances(scene: Scene, frame_id: str, image_name: str) -> dict:
    height, width = scene.image.shape[:2]
    categories = sorted({DETECTOR_WORDS[o.label] for o in scene.objects if o.is_object})
    cat_ids = {name: i + 1 for i, name in enumerate(categories)}
    annotations = []
    for obj in scene.objects:
        mask = scene.masks.get(obj.id)
        if mask is None:
            continue
        contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        polygons = [c.reshape(-1).astype(float).tolist() for c in contours if len(c) >= 3]
        if not polygons:
            continue
        annotations.append(mask_annotation(len(annotations) + 1, 1, cat_ids[DETECTOR_WORDS[obj.label]], mask,
                                           polygons, score=1.0, track_id=obj.track_id))
    return {
        "info": {"description": f"synthetic instance masks of frame {frame_id}"},
        "images": [{"id": 1, "file_name": image_name, "width": width, "height": height}],
        "annotations": annotations,
        "categories": [{"id": i, "name": n} for n, i in cat_ids.items()],
    }


def write_raw_sequence(scenes: list[Scene], root: Path | str, date: str = "2000_01_01", drive: int = 1) -> Path:
    """Write scenes in the KITTI raw layout under ``root``; return the drive folder.

    Beside the raw layout's files each frame gets ``instances/<frame>.json`` (COCO
    instance masks, detector words as categories), ``label_2/<frame>.txt`` (KITTI
    object labels) and ``truth/<frame>.json`` (LiDAR-frame truth boxes with track
    ids, and the object id each point hit).
    """
    from latte.labels.kitti import box_to_object, format_label_line

    date_dir = Path(root) / date
    drive_dir = date_dir / f"{date}_drive_{drive:04d}_sync"
    folders = {
        name: drive_dir / name
        for name in ("velodyne_points/data", "image_02/data", "instances", "label_2", "truth")
    }
    for folder in folders.values():
        folder.mkdir(parents=True, exist_ok=True)
    calib = scenes[0].calibration
    _write_raw_calibration(date_dir, calib)
    for k, scene in enumerate(scenes):
        frame = f"{k:010d}"
        scene.points.astype("<f4").tofile(folders["velodyne_points/data"] / f"{frame}.bin")
        cv2.imwrite(str(folders["image_02/data"] / f"{frame}.png"), cv2.cvtColor(scene.image, cv2.COLOR_RGB2BGR))
        coco = _coco_instances(scene, frame, f"{frame}.png")
        (folders["instances"] / f"{frame}.json").write_text(json.dumps(coco))
        lines = [format_label_line(box_to_object(o.box, calib, o.label)) for o in scene.objects if o.is_object]
        (folders["label_2"] / f"{frame}.txt").write_text("\n".join(lines) + "\n")
        truth = {
            "objects": [
                {"id": o.id, "track_id": o.track_id, "label": o.label, "center": list(o.box.center),
                 "size": list(o.box.size), "yaw": o.box.yaw}
                for o in scene.objects
            ],
        }
        (folders["truth"] / f"{frame}.json").write_text(json.dumps(truth))
        np.save(folders["truth"] / f"{frame}_point_ids.npy", scene.point_ids.astype(np.int16))
    return drive_dir


def _write_raw_calibration(date_dir: Path, calib: Calibration) -> None:
    def row(values: np.ndarray) -> str:
        return " ".join(f"{v:.6e}" for v in np.asarray(values).reshape(-1))

    width, height = calib.image_size or KITTI_IMAGE_SIZE
    cam = [
        "calib_time: synthetic",
        f"S_rect_02: {width:.6e} {height:.6e}",
        f"R_rect_00: {row(calib.R0_rect)}",
        f"P_rect_02: {row(calib.P2)}",
    ]
    velo = ["calib_time: synthetic", f"R: {row(calib.T_cam_velo[:3, :3])}", f"T: {row(calib.T_cam_velo[:3, 3])}"]
    (date_dir / "calib_cam_to_cam.txt").write_text("\n".join(cam) + "\n")
    (date_dir / "calib_velo_to_cam.txt").write_text("\n".join(velo) + "\n")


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
               ego_yaw_rate: float = 0.03, lidar: LidarConfig = LidarConfig()) -> tuple[list[Scene], list[np.ndarray]]:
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
