"""One-click boxes: grow the clicked point's cluster, then fit a tight oriented box.

Clustering has DBSCAN semantics restricted to the clicked object: a point is a
core point when at least ``min_samples`` non-ground points (itself included) lie
within ``eps`` of it; the cluster grows outward from the seed through core points
only, picking up the border points they reach.  ``eps`` widens with range because
the beams spread (HDL-64E rings are ~0.4 degrees apart).

The box's yaw comes from a search over 90 angles in [0, pi/2), as LATTE's, of
the L-shape fit (Zhang et al., 2017), measured against the faces that look
towards the sensor: a LiDAR sees only an object's near side, so the far faces
carry no points.  The footprint is the points' extent in that orientation; where
it is shorter than the class's size prior, it is grown away from the sensor,
keeping the visible faces where the points put them.  The height runs from the
local ground plane to the highest point.

Two repairs use the prior for vehicles.  A cluster much bigger than a car has
merged with a wall, hedge or neighbour; a much smaller one is a sparse view whose
other parts are separate clusters.  Either way the footprint of the prior's size
holding the click is searched that best explains the points as a solid object:
points on its faces turned to the sensor count for it, points hidden inside it or
crowding the free space around it count against it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from latte.geometry import Box3D, wrap_angle
from latte.ground import GroundModel

# Median KITTI sizes (length, width, height) in metres, used to complete partial views.
SIZE_PRIORS: dict[str, tuple[float, float, float]] = {
    "Car": (3.9, 1.6, 1.56),
    "Van": (5.1, 1.9, 2.2),
    "Truck": (10.0, 2.6, 3.4),
    "Pedestrian": (0.8, 0.6, 1.73),
    "Person_sitting": (0.8, 0.6, 1.27),
    "Cyclist": (1.76, 0.6, 1.73),
    "Tram": (16.0, 2.5, 3.5),
}


class NoObjectError(ValueError):
    """The click found no object: ground, empty space, or too few points.

    ``oversized``: the cluster was refused for its size (more points or a wider span
    than an object has): a building, vegetation, or an object bigger than the limits.
    """

    def __init__(self, message: str, oversized: bool = False):
        super().__init__(message)
        self.oversized = oversized


@dataclass(frozen=True)
class OneClickConfig:
    """Clustering and box fitting settings (defaults measured on the KITTI object frames)."""

    eps: float = 0.15  # m: neighbourhood radius near the sensor, where points are dense
    eps_per_metre: float = 0.02  # the radius grows to this fraction of the range
    min_samples: int = 4  # neighbours (self included) that make a core point
    z_scale: float = 0.5  # heights count this much in the neighbourhood: beams are far apart vertically
    min_height_ratio: float = 0.75  # a cluster lower than this share of its prior's height gets the prior's
    merge_margin: float = 0.9  # m: a vehicle cluster this much over its prior has merged with clutter
    sparse_ratio: float = 0.6  # a vehicle cluster shorter than this share of its prior is a sparse view
    gather_margin: float = 0.2  # m: a sparse view pools the points within its prior's diagonal plus this
    gather_min_height: float = 0.25  # m above the ground plane, so ground residue is not pooled
    # Both keep the best prior-sized footprint holding the click, searched over
    window_yaws: int = 36  # these headings,
    window_step: float = 0.2  # m, these positions,
    window_margin: float = 0.3  # m: scored by its face points less hidden ones and those in a band this wide,
    window_skin: float = 0.8  # m: how deep a visible face's points may lie (sloped rears, windscreens)
    window_penalty: float = 2.0  # each band or hidden point counting this much
    window_points: int = 500  # footprints are scored on an evenly strided sample this big at most
    pick_radius: float = 0.6  # m: the click must be this close to a point
    snap_radius: float = 1.5  # m: a click on a stray point joins the nearest core point this close
    max_restarts: int = 4  # clusters too small to be objects tried before giving up
    min_points: int = 5  # smaller clusters are noise, not objects
    max_points: int = 15000  # more and the cluster is a building or vegetation (a bus at 5 m has ~8000)
    max_extent: float = 25.0  # m: bigger clusters are buildings or vegetation (a semi-trailer is ~17 m)
    yaw_steps: int = 90
    yaw_points: int = 600  # the yaw search runs on an evenly strided sample this big at most
    yaw_criterion: str = "both"  # "variance" (LATTE), "closeness" (Zhang), or "both": the tighter rectangle wins
    closeness_floor: float = 0.1  # m: distances below this count as on the face (noise)
    size_priors: dict[str, tuple[float, float, float]] = field(default_factory=lambda: dict(SIZE_PRIORS))


@dataclass(frozen=True)
class OneClickResult:
    """A fitted box, the frame indices (K,) of its cluster's points, and the class guessed for its prior."""

    box: Box3D
    point_indices: np.ndarray
    shape_class: str | None


class FrameIndex:
    """A frame's points with its ground labels and spatial indices, built once per frame.

    ``points`` (N, 4) float32 LiDAR frame; ``ground`` (N,) bool; ``ground_model`` the planes.
    """

    def __init__(
        self, points: np.ndarray, ground: np.ndarray, ground_model: GroundModel, config: OneClickConfig | None = None
    ):
        z_scale = (config or OneClickConfig()).z_scale
        self.points = points
        self.ground = ground
        self.ground_model = ground_model
        self.all_tree = cKDTree(points[:, :3])
        self.object_indices = np.flatnonzero(~ground)
        self.object_xyz = np.asarray(points[self.object_indices, :3], dtype=np.float64)
        self.z_scale = z_scale
        self.object_tree = cKDTree(self.object_xyz * np.array([1.0, 1.0, z_scale]))
        self.object_range = np.hypot(self.object_xyz[:, 0], self.object_xyz[:, 1])
        # Position of each frame point in the object arrays (-1 for ground points).
        self.object_position = np.full(len(points), -1, dtype=np.int64)
        self.object_position[self.object_indices] = np.arange(len(self.object_indices))

    def tree_xyz(self, positions: np.ndarray) -> np.ndarray:
        """Return object points at ``positions`` in the clustering metric (z scaled)."""
        return self.object_xyz[positions] * np.array([1.0, 1.0, self.z_scale])

    def near(self, xyz: np.ndarray, radius: float) -> np.ndarray:
        """Return the object-array positions of the points within ``radius`` of (3,) ``xyz`` (z scaled)."""
        query = np.asarray(xyz, dtype=np.float64) * np.array([1.0, 1.0, self.z_scale])
        return np.asarray(self.object_tree.query_ball_point(query, radius), dtype=np.intp)


def _core_mask(index: FrameIndex, positions: np.ndarray, radius: np.ndarray, config: OneClickConfig) -> np.ndarray:
    counts = index.object_tree.query_ball_point(index.tree_xyz(positions), radius[positions], return_length=True)
    return np.asarray(counts) >= config.min_samples


def _grow(index: FrameIndex, start: int, radius: np.ndarray, config: OneClickConfig) -> np.ndarray:
    """Return the boolean membership (M,) of the DBSCAN cluster grown from core point ``start``."""
    xyz, tree = index.object_xyz, index.object_tree
    in_cluster = np.zeros(len(xyz), dtype=bool)
    in_cluster[start] = True
    frontier = np.array([start])
    reached = np.zeros(len(xyz), dtype=bool)
    lo, hi = xyz[start, :2].copy(), xyz[start, :2].copy()
    total = 1
    while len(frontier):
        neighbours = tree.query_ball_point(index.tree_xyz(frontier), radius[frontier], return_sorted=False)
        core = [n for n in neighbours if len(n) >= config.min_samples]
        if not core:
            break
        reached[np.concatenate(core)] = True  # marking beats np.unique on long neighbour lists
        reached &= ~in_cluster
        frontier = np.flatnonzero(reached)
        reached[frontier] = False
        in_cluster[frontier] = True
        total += len(frontier)
        if total > config.max_points:
            raise NoObjectError(
                f"the cluster has more than {config.max_points} points: a building or vegetation, not an object",
                oversized=True,
            )
        if len(frontier):
            lo = np.minimum(lo, xyz[frontier, :2].min(axis=0))
            hi = np.maximum(hi, xyz[frontier, :2].max(axis=0))
            if (hi - lo).max() > config.max_extent:
                # Stop early: growing a whole building or hedge row costs seconds.
                raise NoObjectError(
                    f"the cluster spans more than {config.max_extent:.0f} m: a building or vegetation, not an object",
                    oversized=True,
                )
    return in_cluster


def grow_cluster(index: FrameIndex, seed: int, config: OneClickConfig) -> np.ndarray:
    """Return the object-array positions (K,) of the seed's cluster, DBSCAN semantics.

    ``seed`` is a position in ``index.object_xyz``.  A seed that is not itself a
    core point, or whose cluster is too small to be an object (a wheel, a mirror),
    starts over from the nearest core point within ``snap_radius`` outside what
    was tried: a click lands on such stray parts as often as on the surface.
    Raises :class:`NoObjectError` when no object is found that near.
    """
    xyz = index.object_xyz
    radius = np.maximum(config.eps, config.eps_per_metre * index.object_range)
    near = index.near(xyz[seed], config.snap_radius)
    cores = near[_core_mask(index, near, radius, config)] if len(near) else near
    cores = cores[np.argsort(np.linalg.norm(xyz[cores] - xyz[seed], axis=1))]
    if len(cores) == 0:
        raise NoObjectError(
            f"only {len(near)} point(s) within {config.snap_radius} m of the click and none has "
            f"{config.min_samples} neighbours within {radius[seed]:.2f} m: no object there"
        )
    if _core_mask(index, np.array([seed]), radius, config)[0]:
        cores = np.concatenate([[seed], cores[cores != seed]])
    tried = np.zeros(len(xyz), dtype=bool)
    best = np.array([seed])
    for start in cores[: config.max_restarts + 1]:
        if tried[start]:
            continue
        members = _grow(index, int(start), radius, config)
        if np.count_nonzero(members) >= config.min_points:
            members[seed] = True
            return np.flatnonzero(members)
        tried |= members
        if np.count_nonzero(members) > len(best):
            best = np.flatnonzero(members)
    return best


def _near_faces(c: np.ndarray, sensor: np.ndarray) -> np.ndarray:
    """For (A, N) coordinates along A axes, return (A,) the extreme face nearer the sensor (A,)."""
    lo, hi = c.min(axis=1), c.max(axis=1)
    return np.where(np.abs(lo - sensor) <= np.abs(hi - sensor), lo, hi)


def fit_yaw(
    xy: np.ndarray, steps: int = 90, sensor: tuple[float, float] = (0.0, 0.0), criterion: str = "closeness",
    floor: float = 0.1,
) -> float:
    """Return the footprint orientation in [0, pi/2) of (N, 2) points by an L-shape search over ``steps`` angles.

    At each candidate angle every point is measured against the nearer of the two
    faces turned to the sensor.  ``"variance"`` (LATTE's criterion) picks the
    angle whose two point groups have the least summed variance of that distance;
    ``"closeness"`` (Zhang et al.) the one maximising the sum of inverse distances
    (each at least ``floor``), which holds up better when one face dominates.
    """
    if criterion not in ("closeness", "variance"):  # "both" is fit_box's choice between them
        raise ValueError(f"criterion must be 'closeness' or 'variance', got {criterion!r}")
    theta = np.arange(steps) * (np.pi / 2 / steps)
    e1 = np.stack([np.cos(theta), np.sin(theta)])  # (2, A)
    e2 = np.stack([-np.sin(theta), np.cos(theta)])
    c1, c2 = (xy @ e1).T, (xy @ e2).T  # (A, N)
    s = np.asarray(sensor)
    d1 = np.abs(c1 - _near_faces(c1, s @ e1)[:, None])
    d2 = np.abs(c2 - _near_faces(c2, s @ e2)[:, None])
    if criterion == "closeness":
        score = (1.0 / np.maximum(np.minimum(d1, d2), floor)).sum(axis=1)
        return float(theta[int(np.argmax(score))])
    on1 = d1 <= d2
    cost = _masked_var(d1, on1) + _masked_var(d2, ~on1)
    return float(theta[int(np.argmin(cost))])


def _rectangle_area(xy: np.ndarray, theta: float) -> float:
    c, s = math.cos(theta), math.sin(theta)
    return float(np.ptp(xy @ np.array([c, s])) * np.ptp(xy @ np.array([-s, c])))


def _masked_var(d: np.ndarray, mask: np.ndarray) -> np.ndarray:
    n = mask.sum(axis=1)
    safe = np.maximum(n, 1)
    mean = (d * mask).sum(axis=1) / safe
    var = (d * d * mask).sum(axis=1) / safe - mean**2
    return np.where(n > 0, var, 0.0)


def guess_shape_class(length: float, width: float, height: float) -> str | None:
    """Guess which size prior fits a cluster's observed extent (metres), or None for no prior.

    ``length`` and ``width`` are the longer and shorter footprint extents.
    """
    if height < 0.5 or length > 6.0:
        return None  # kerbs and clutter; trucks, buses, trams are too varied for a prior
    if length <= 1.2 and width <= 1.2 and height >= 1.45:
        return "Pedestrian"  # lower small clusters are mostly vehicles seen in part
    if 1.2 <= length <= 2.2 and width <= 0.8 and height >= 1.6:
        return "Cyclist"
    return "Van" if height >= 1.85 else "Car"


def fit_box(
    xyz: np.ndarray,
    ground_z: float,
    config: OneClickConfig = OneClickConfig(),
    label: str | None = None,
    sensor: tuple[float, float] = (0.0, 0.0),
) -> tuple[Box3D, str | None]:
    """Fit an oriented box to (N, 3) cluster points; return it and the class whose prior shaped it.

    ``label`` forces that class's size prior; otherwise one is guessed from the
    observed extent.  ``ground_z`` is the local ground height under the cluster.
    """
    xy = xyz[:, :2]
    sample = xy[:: max(1, -(-len(xy) // config.yaw_points))]  # the heading needs no more points than this
    if config.yaw_criterion == "both":
        # Each criterion fails where the other holds: keep the one whose rectangle is tighter.
        candidates = [
            fit_yaw(sample, config.yaw_steps, sensor, c, config.closeness_floor) for c in ("variance", "closeness")
        ]
        theta = min(candidates, key=lambda t: _rectangle_area(sample, t))
    else:
        theta = fit_yaw(sample, config.yaw_steps, sensor, config.yaw_criterion, config.closeness_floor)
    axes = np.array([[math.cos(theta), math.sin(theta)], [-math.sin(theta), math.cos(theta)]])
    c = xy @ axes.T  # (N, 2) coordinates along the two axes
    lo, hi = c.min(axis=0), c.max(axis=0)
    extent = hi - lo
    s = axes @ np.asarray(sensor)
    zmin, top = float(xyz[:, 2].min()), float(xyz[:, 2].max())
    bottom = min(zmin, max(ground_z, zmin - 0.6))
    height = max(top - bottom, 0.05)
    long_axis = int(np.argmax(extent))
    shape = label if label is not None else guess_shape_class(extent.max(), extent.min(), height)
    prior = config.size_priors.get(shape) if shape is not None else None
    if prior is not None and extent.max() <= prior[1] + 0.5 and prior[0] > prior[1] + 0.5:
        # Only one face's worth is seen (a car from behind or in front): which axis
        # is the length cannot be told from the points, and the face seen is the
        # one across the line of sight, so the length runs along it.
        centre_dir = (lo + hi) / 2 - s
        long_axis = int(np.argmax(np.abs(centre_dir)))
    if prior is not None:
        if height < config.min_height_ratio * prior[2]:
            height = prior[2]  # the top was not seen: glass lets the beams through
        target = np.empty(2)
        target[long_axis], target[1 - long_axis] = prior[0], prior[1]
        for k in range(2):
            if extent[k] < target[k]:
                grow = target[k] - extent[k]
                if abs(lo[k] - s[k]) <= abs(hi[k] - s[k]):
                    hi[k] += grow  # the near face is lo: grow away from the sensor
                else:
                    lo[k] -= grow
    extent = np.maximum(hi - lo, 0.05)
    centre_xy = ((lo + hi) / 2) @ axes
    yaw = theta if long_axis == 0 else theta + math.pi / 2
    box = Box3D(
        center=(float(centre_xy[0]), float(centre_xy[1]), bottom + height / 2),
        size=(float(extent[long_axis]), float(extent[1 - long_axis]), height),
        yaw=wrap_angle(yaw),
    )
    return box, shape


def one_click(
    index: FrameIndex, click: np.ndarray, config: OneClickConfig = OneClickConfig(), label: str | None = None
) -> OneClickResult:
    """Fit a box to the object under a clicked LiDAR-frame point (3,).

    Raises :class:`NoObjectError` with a readable reason when there is no object:
    the click is far from every point, on the ground, or on a lone point.
    """
    click = np.asarray(click, dtype=np.float64).reshape(3)
    if len(index.points) == 0:
        raise NoObjectError("the frame has no points")
    distance, nearest = index.all_tree.query(click)
    if distance > config.pick_radius:
        raise NoObjectError(f"no point within {config.pick_radius} m of the click (nearest is {distance:.2f} m away)")
    if index.ground[nearest]:
        raise NoObjectError("the clicked point is ground: click a point of the object itself")
    seed = int(index.object_position[nearest])
    members = grow_cluster(index, seed, config)
    if len(members) < config.min_points:
        raise NoObjectError(f"only {len(members)} points in the cluster: too few for an object")
    box, shape, observed = _fit_members(index, members, config, label)
    prior = config.size_priors.get(shape) if shape in VEHICLES else None
    too_big = prior is not None and max(observed[0] - prior[0], observed[1] - prior[1]) > config.merge_margin
    if too_big:
        # Merged with a wall, a hedge or a neighbour: keep the points of the
        # prior-sized footprint around the click that has free space around it.
        inside = best_window(index.object_xyz[members], index.object_xyz[seed], prior[:2], config)
        if config.min_points <= np.count_nonzero(inside) < len(members):
            members = members[inside]
            box, shape, observed = _fit_members(index, members, config, label)
    elif prior is not None and observed[0] < config.sparse_ratio * prior[0]:
        # A sparse view (far, grazing, behind glass): other parts of the object are
        # separate clusters.  Pool the points around it and keep the best footprint.
        centre = index.object_xyz[members].mean(axis=0)
        near = index.near(centre, float(np.hypot(prior[0], prior[1])) + config.gather_margin)
        pts = index.object_xyz[near]
        above = pts[:, 2] - index.ground_model.ground_z(pts[:, :2]) >= config.gather_min_height
        pool = np.union1d(members, near[above])
        inside = best_window(index.object_xyz[pool], index.object_xyz[seed], prior[:2], config)
        gathered = np.union1d(members, pool[inside])
        if len(gathered) > len(members):
            members = gathered
            box, shape, observed = _fit_members(index, members, config, label)
    return OneClickResult(box=box, point_indices=index.object_indices[members], shape_class=shape)


VEHICLES = ("Car", "Van")


def best_window(
    xyz: np.ndarray, seed: np.ndarray, size: tuple[float, float], config: OneClickConfig,
    sensor: tuple[float, float] = (0.0, 0.0),
) -> np.ndarray:
    """Return the (N,) mask of points in the best prior-sized footprint holding the seed.

    Footprints of ``size`` (length, width) are tried over ``window_yaws`` headings
    in [0, pi) and positions on a ``window_step`` grid that keep the seed inside.
    A solid object shows the sensor only its near faces, so a footprint scores the
    points within ``window_skin`` of a face turned to the sensor, less
    ``window_penalty`` for each point deeper inside it (those would be hidden
    behind the object) and for each point in a ``window_margin`` band around it
    (an object stands in free space).
    """
    yaws = np.arange(config.window_yaws) * (np.pi / config.window_yaws)
    half = np.asarray(size) / 2
    offs_l = np.arange(-half[0], half[0] + 1e-9, config.window_step)
    offs_w = np.arange(-half[1], half[1] + 1e-9, config.window_step)
    rel_all = xyz[:, :2] - seed[:2]
    rel = rel_all[:: max(1, len(rel_all) // config.window_points)]  # scoring needs no more points than this
    rel_sensor = np.asarray(sensor) - seed[:2]
    best, best_score = (0.0, 0.0, 0.0), -np.inf
    for yaw in yaws:
        axes = np.array([[math.cos(yaw), math.sin(yaw)], [-math.sin(yaw), math.cos(yaw)]])
        in_axis, skin_axis, near_axis = [], [], []
        for k, offs in enumerate((offs_l, offs_w)):
            coord = rel @ axes[k]  # (N,) along this axis
            s = float(rel_sensor @ axes[k])
            d = np.abs(coord[None, :] - offs[:, None])  # (O, N): from each window centre
            in_axis.append(d <= half[k])
            # The face turned to the sensor along this axis (none when the sensor is level with the window).
            face = np.where(s < offs - half[k], offs - half[k], np.where(s > offs + half[k], offs + half[k], np.nan))
            skin_axis.append(np.abs(coord[None, :] - face[:, None]) <= config.window_skin)
            near_axis.append(d <= half[k] + config.window_margin)
        in_u, in_v = (m.astype(np.float64) for m in in_axis)
        skin_u = (in_axis[0] & skin_axis[0]).astype(np.float64)
        skin_v = (in_axis[1] & skin_axis[1]).astype(np.float64)
        inside = in_u @ in_v.T  # (L, W) point counts
        surface = skin_u @ in_v.T + in_u @ skin_v.T - skin_u @ skin_v.T
        band = near_axis[0].astype(np.float64) @ near_axis[1].T.astype(np.float64) - inside
        score = surface - config.window_penalty * ((inside - surface) + band)
        k = np.unravel_index(int(np.argmax(score)), score.shape)
        if score[k] > best_score:
            best_score, best = score[k], (yaw, offs_l[k[0]], offs_w[k[1]])
    yaw, cu, cv = best
    axes = np.array([[math.cos(yaw), math.sin(yaw)], [-math.sin(yaw), math.cos(yaw)]])
    local = rel_all @ axes.T
    return (np.abs(local[:, 0] - cu) <= half[0]) & (np.abs(local[:, 1] - cv) <= half[1])


def _fit_members(
    index: FrameIndex, members: np.ndarray, config: OneClickConfig, label: str | None
) -> tuple[Box3D, str | None, tuple[float, float]]:
    xyz = index.object_xyz[members]
    centre = xyz[:, :2].mean(axis=0, keepdims=True)
    ground_z = float(index.ground_model.ground_z(centre)[0])
    box, shape = fit_box(xyz, ground_z, config, label)
    local = box.to_local(xyz)
    observed = np.ptp(local[:, :2], axis=0)
    return box, shape, (float(observed[0]), float(observed[1]))
