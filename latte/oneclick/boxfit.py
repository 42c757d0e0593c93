"""Fit an oriented box to a cluster's points: the L-shape heading, then completion from size priors.

The yaw comes from a search over 90 angles in [0, pi/2), as LATTE's, of the L-shape
fit (Zhang et al., 2017), measured against the faces that look towards the sensor: a
LiDAR sees only an object's near side, so the far faces carry no points.  The
footprint is the points' extent in that orientation; where it is shorter than the
class's size prior, it is grown away from the sensor, keeping the visible faces where
the points put them.  The height runs from the ground under it to the highest point.
The heading search is :mod:`~latte.oneclick.lshape`'s, the class a shape shows
:mod:`~latte.oneclick.shape`'s.
"""

from __future__ import annotations

import math

import numpy as np

from latte.geometry import Box3D, wrap_angle
from latte.oneclick.config import DEFAULT_CONFIG, OneClickConfig
from latte.oneclick.lshape import fit_yaws, rectangle_area
from latte.oneclick.shape import body_height, cab_and_body, guess_shape_class, reaches_top_beam, shows_top_only, spans


def _growth_share(rays, axes: np.ndarray, along: tuple[float, float], across: tuple[float, float], k: int,
                  grow: float, far: float, bottom: float, top: float, config: OneClickConfig) -> float:
    """The share of ``grow`` (m along axis ``k``, of the points' ``along`` extent there and the
    box's ``across`` the other axis) to add at the high end, the rest at the low end.

    ``far`` (0 or 1) is the share away from the sensor: the object's own body hides its far end.
    Where the sensor saw through the strip one end would add (most of the rays that cross it
    end well past it) and not through the other's, the box grows at the other end; where it saw
    through both, evenly.  Along an axis seen broadside (a car side-on: its length) the body
    hides neither end, and a part missing is hidden by something nearer: the box grows at the
    end something hides (most rays end well short of it), evenly where both are hidden.  Where
    both ends are mostly hidden, seen from any side, but some rays went through one and none
    through the other, the box grows at the other (the object cannot fill the first).  The
    strips span the other axis less ``see_through_inset`` each side and the heights from
    ``see_through_clearance`` over the bottom (rays pass under a car) to just under the top."""
    other = 1 - k
    z_lo, z_hi = bottom + config.see_through_clearance, top - config.see_through_inset
    if z_hi <= z_lo or across[1] - across[0] <= 2 * config.see_through_inset:
        return far
    state, through_counts = [], []
    for a, b in ((along[1], along[1] + grow), (along[0] - grow, along[0])):  # the high end, then the low
        lo, hi = np.empty(2), np.empty(2)
        lo[k], hi[k] = a, b
        lo[other], hi[other] = across[0] + config.see_through_inset, across[1] - config.see_through_inset
        counts = rays.rays_at(axes, lo, hi, z_lo, z_hi, config.see_through_beyond)
        state.append(_view(counts, config))
        through_counts.append(counts[0])
    high, low = state
    if (high == "empty") != (low == "empty"):
        return 0.0 if high == "empty" else 1.0
    if high == "empty":
        return 0.5
    if high == low == "hidden" and min(through_counts) == 0 and max(through_counts) >= config.see_through_min:
        # Both ends mostly hidden, but rays went through one of them and none through the other: the
        # object cannot fill the first (glass lets a few through, not where the end is hidden whole).
        return 1.0 if through_counts[0] == 0 else 0.0
    centre = np.array([(along[0] + along[1]) / 2, (across[0] + across[1]) / 2])  # the line of sight to it
    if abs(centre[0]) < config.broadside_view * float(np.hypot(*centre)):
        if (high == "hidden") != (low == "hidden"):
            return 1.0 if high == "hidden" else 0.0
        if high == "hidden":
            return 0.5
    return far


def _hidden_below(rays, axes: np.ndarray, lo: np.ndarray, hi: np.ndarray, ground_z: float, zmin: float,
                  config: OneClickConfig) -> bool:
    """Whether the sensor's view of the space under a cluster (its footprint ``lo``, ``hi`` (2,) in
    ``axes``, from ``see_through_clearance`` over the ground at ``ground_z`` to ``see_through_inset``
    under its lowest point ``zmin``) was mostly blocked by something nearer: then the cluster is the
    top of an object standing on the ground (a pedestrian behind a parked car), not hanging there."""
    z_lo, z_hi = ground_z + config.see_through_clearance, zmin - config.see_through_inset
    if z_hi <= z_lo:
        return False
    return _view(rays.rays_at(axes, lo, hi, z_lo, z_hi, config.see_through_beyond), config) == "hidden"


def stood_on_ground(xyz: np.ndarray, box: Box3D, config: OneClickConfig = DEFAULT_CONFIG) -> bool:
    """Whether :func:`fit_box` stood (N, 3) points on the ground because something nearer hides what is
    under them (see :func:`_hidden_below`): their lowest is higher over the box's bottom than a
    bottom reaches down on its own (``ground_gap``; the centimetre keeps that reach's rounding out)."""
    return float(xyz[:, 2].min()) - box.bottom_z > config.ground_gap + 0.01


def _view(counts: tuple[int, int, int], config: OneClickConfig) -> str | None:
    """What a region's ``(through, hidden, stopped)`` ray counts (``FrameIndex.rays_at``) say of it:
    "empty" where most rays (``see_through_min`` at least) went through it, "hidden" where most ended
    short of it, else None."""
    through, hidden, stopped = counts
    crossing = through + hidden + stopped
    if through >= config.see_through_min and 2 * through > crossing:
        return "empty"
    if hidden >= config.see_through_min and 2 * hidden > crossing:
        return "hidden"
    return None


def _in_axes(xy: np.ndarray, theta: float, sensor: tuple[float, float]) -> tuple[np.ndarray, ...]:
    """The axes (2, 2) of heading ``theta``, the (N, 2) points ``xy`` along them, their extent
    ``lo``, ``hi`` (2,) and the ``sensor`` (2,) along them."""
    axes = np.array([[math.cos(theta), math.sin(theta)], [-math.sin(theta), math.cos(theta)]])
    c = xy @ axes.T
    return axes, c, c.min(axis=0), c.max(axis=0), axes @ np.asarray(sensor)


def _on_faces(c: np.ndarray, lo: np.ndarray, hi: np.ndarray, within: float) -> float:
    """The share of points ``c`` (N, 2, in a rectangle's axes) within ``within`` m of one of the
    sides of the rectangle ``lo``, ``hi`` (2,) that holds them."""
    inside = np.minimum(c - lo, hi - c)  # (N, 2): how far in from the nearer side along each axis
    return float(np.mean(inside.min(axis=1) <= within))


def _without_mirrors(c: np.ndarray, rise: np.ndarray, lo: np.ndarray, hi: np.ndarray, k: int,
                     config: OneClickConfig) -> tuple[np.ndarray, np.ndarray]:
    """The extent ``lo``, ``hi`` (2,) of points ``c`` (N, 2, in the box's axes) with axis ``k`` (a
    vehicle's width) running only as far as its body: a few points at mirror height (``mirror_rise``
    m over the bottom, ``rise`` (N,)) that stand out of the body's sides (what the points lower and
    higher span) by at most ``mirror_reach`` m, away from the ends (``mirror_inset`` m in from
    them, along the other axis), are its side mirrors, which KITTI's boxes leave out."""
    across, along = c[:, k], c[:, 1 - k]
    band = (rise >= config.mirror_rise[0]) & (rise <= config.mirror_rise[1])
    body = across[~band]
    if len(body) < config.mirror_body_points:
        return lo, hi
    lo, hi = lo.copy(), hi.copy()
    most = max(config.mirror_points, config.mirror_share * len(across))
    inside = (along >= lo[1 - k] + config.mirror_inset) & (along <= hi[1 - k] - config.mirror_inset)
    for edge, beyond, bound in ((float(body.min()), across < body.min() - config.mirror_tolerance, lo),
                                (float(body.max()), across > body.max() + config.mirror_tolerance, hi)):
        if 0 < np.count_nonzero(beyond) <= most and np.all(inside[beyond]) \
                and abs(bound[k] - edge) <= config.mirror_reach:
            bound[k] = edge
    return lo, hi


def fit_box(
    xyz: np.ndarray,
    ground_z: float,
    config: OneClickConfig = DEFAULT_CONFIG,
    label: str | None = None,
    sensor: tuple[float, float] = (0.0, 0.0),
    top_elevation: float | None = None,
    rays=None,
    near_yaw: tuple[float, float] | None = None,
    along_yaw: float | None = None,
) -> tuple[Box3D, str | None]:
    """Fit an oriented box to (N, 3) cluster points; return it and the class whose prior shaped it.

    ``label`` forces that class's size prior; otherwise one is guessed from the
    observed extent and height profile.  ``ground_z`` is the local ground height under
    the cluster.  ``top_elevation`` (rad): the frame's highest beam; a top seen that high
    was cut by the field of view (a truck near the sensor), so the prior's height is kept.
    ``rays``: the frame's points as a :class:`~latte.oneclick.index.FrameIndex` (its
    ``rays_at``, the sensor at the origin); with them a side shorter than the prior grows where
    the sensor did not see through, or where something nearer hides it (see :func:`_growth_share`),
    not always away from the sensor.  ``near_yaw`` (yaw, within), radians: the heading is searched
    only within ``within`` of ``yaw`` (a tracked object's, modulo pi/2).  ``along_yaw`` (rad, modulo
    pi): the way the traffic around runs (:func:`~latte.oneclick.heading.traffic_heading`), for a
    cluster too sparse to show its heading: it is searched within ``config.heading_within`` of
    that way, and a vehicle's length runs along it.
    """
    tracked = near_yaw is not None
    if along_yaw is not None and not tracked:
        near_yaw = (along_yaw, config.heading_within)
    xy = xyz[:, :2]
    sample = xy[:: max(1, -(-len(xy) // config.yaw_points))]  # the heading needs no more points than this
    if config.yaw_criterion == "both":
        # Each criterion fails where the other holds: keep the one whose rectangle is tighter.
        candidates = fit_yaws(sample, config.yaw_steps, sensor, ("variance", "closeness"), config.closeness_floor,
                              near_yaw)
        theta = min(candidates, key=lambda t: rectangle_area(sample, t))
    else:
        theta = fit_yaws(sample, config.yaw_steps, sensor, (config.yaw_criterion,), config.closeness_floor,
                         near_yaw)[0]
    axes, c, lo, hi, s = _in_axes(xy, theta, sensor)
    extent = hi - lo
    top_at = int(np.argmax(xyz[:, 2]))
    zmin, top = float(xyz[:, 2].min()), float(xyz[top_at, 2])
    bottom = min(zmin, max(ground_z, zmin - config.ground_gap))
    if rays is not None and zmin - ground_z > config.low_unseen and extent.max() <= config.cyclist_length[1] \
            and extent.min() <= config.pedestrian_max_footprint \
            and _hidden_below(rays, axes, lo, hi, ground_z, zmin, config):
        # A person's size, its lower part hidden by something nearer (a pedestrian behind a parked
        # car): it stands on the ground.
        bottom = ground_z
    height = max(top - bottom, config.min_box_side)
    long_axis = int(np.argmax(extent))
    cut = reaches_top_beam(xyz, top_elevation, config)
    if label is not None:
        shape = label
    else:
        body = body_height(np.column_stack([c, xyz[:, 2]]), bottom, config)
        along, rise = c[:, long_axis], xyz[:, 2] - bottom  # the height profile along the length
        shape = guess_shape_class(extent.max(), extent.min(), height, config, body, cut,
                                  spans(along, rise, height, config))
    prior = config.size_priors.get(shape) if shape is not None else None
    if label is None and shape in ("Car", "Van") and extent.max() >= config.cab_truck_length \
            and extent.min() >= config.cab_truck_width and body >= config.cab_part_height \
            and cab_and_body(along, rise, config):
        # A cab and a cargo body apart, tall over most of the footprint (not a car merged with a
        # fence): a light truck, seen whole (both parts), so its own size.
        shape, prior = "Truck", None
    if shape in config.keeps_footprint and len(xyz) >= config.footprint_min_points and not tracked \
            and _on_faces(c, lo, hi, config.person_face) < config.person_faces_share:
        # A person's points are a body's, not a box's faces (legs in a stride, shoulders, arms):
        # the box runs along their principal axis, which no L-shape reads.
        centred = xy - xy.mean(axis=0)
        _, vectors = np.linalg.eigh(centred.T @ centred)
        theta = math.atan2(float(vectors[1, 1]), float(vectors[0, 1]))
        axes, c, lo, hi, s = _in_axes(xy, theta, sensor)
        extent = hi - lo
        long_axis = int(np.argmax(extent))
    if prior is not None and extent.max() <= prior[1] + config.one_face_margin \
            and prior[0] > prior[1] + config.one_face_margin:
        # Only one face's worth is seen (a car from behind or in front): which axis
        # is the length cannot be told from the points.  Among traffic it runs the
        # traffic's way; else the face seen is the one across the line of sight, so
        # the length runs along that.
        if along_yaw is not None and shape in ("Car", "Van", "Truck"):
            off = abs((theta - along_yaw + math.pi / 2) % math.pi - math.pi / 2)
            long_axis = 0 if off <= math.pi / 4 else 1
        else:
            centre_dir = (lo + hi) / 2 - s
            long_axis = int(np.argmax(np.abs(centre_dir)))
    if shape in config.mirror_classes:
        lo, hi = _without_mirrors(c, xyz[:, 2] - bottom, lo, hi, 1 - long_axis, config)
        extent = hi - lo
    if prior is not None:
        if height < config.min_height_ratio * prior[2] or (cut and height < prior[2]):
            height = prior[2]  # the top was not seen: glass lets the beams through, or above the highest beam
        target = np.empty(2)
        target[long_axis], target[1 - long_axis] = prior[0], prior[1]
        if shape in config.keeps_length and extent[long_axis] >= config.truck_length[0]:
            target[long_axis] = extent[long_axis]  # a truck's length is its own: keep what was seen
        if shape in config.keeps_footprint and len(xyz) >= config.footprint_min_points:
            # A person seen densely shows the footprint itself (a stride, a bag, arms), and a heading
            # no L-shape can read: the prior is only the least each side may be.
            # A side that shows less than that is a face seen squarely (its depth is hidden): it gets
            # the prior's width.
            target = np.where(extent >= config.footprint_min_side, extent, prior[1])
        grow = np.maximum(target - extent, 0.0)
        far = np.where(np.abs(lo - s) <= np.abs(hi - s), 1.0, 0.0)  # away from the sensor: keep the near faces
        if shows_top_only(shape, zmin, ground_z, config):
            # Nothing of its lower part seen (a cyclist behind a parked car): what shows is the top,
            # which stands over the middle (a rider over the bicycle), not a face: grow both ways.
            far[:] = 0.5
        elif rays is not None:
            for k in np.flatnonzero(grow >= config.see_through_min_grow):
                # The strips an end adds span the other side as it will be grown.
                wide_lo, wide_hi = lo - grow * (1.0 - far), hi + grow * far
                far[k] = _growth_share(rays, axes, (lo[k], hi[k]), (wide_lo[1 - k], wide_hi[1 - k]), k,
                                       float(grow[k]), float(far[k]), bottom, min(top, bottom + height), config)
        hi += grow * far
        lo -= grow * (1.0 - far)
    extent = np.maximum(hi - lo, config.min_box_side)
    centre_xy = ((lo + hi) / 2) @ axes
    yaw = theta if long_axis == 0 else theta + math.pi / 2
    box = Box3D(
        center=(float(centre_xy[0]), float(centre_xy[1]), bottom + height / 2),
        size=(float(extent[long_axis]), float(extent[1 - long_axis]), height),
        yaw=wrap_angle(yaw),
    )
    return box, shape
