"""One-click: the clicked point's cluster, its fitted box, and the repairs vehicles get.

Two repairs use the prior for vehicles: a cluster much bigger than its prior has merged
with clutter, a much smaller one is a sparse view (see :mod:`latte.oneclick.window`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from latte.geometry import Box3D
from latte.oneclick.backdrop import before_backdrop
from latte.oneclick.boxfit import fit_box, stood_on_ground
from latte.oneclick.cluster import grow_cluster, smaller_than_any_object
from latte.oneclick.config import NoObjectError, OneClickConfig
from latte.oneclick.heading import facing, traffic_heading
from latte.oneclick.index import FrameIndex
from latte.oneclick.shape import reaches_top_beam
from latte.oneclick.window import best_window

VEHICLE_CLASSES = ("Car", "Van", "Truck")
PEOPLE = ("Pedestrian", "Cyclist")


@dataclass(frozen=True)
class OneClickResult:
    """A fitted box, the frame indices (K,) of its cluster's points, and the class guessed for its prior."""

    box: Box3D
    point_indices: np.ndarray
    shape_class: str | None


def one_click(index: FrameIndex, click: np.ndarray, label: str | None = None,
              keep: np.ndarray | None = None, hint: str | None = None,
              neighbours: Sequence[Box3D] = ()) -> OneClickResult:
    """Fit a box to the object under a clicked LiDAR-frame point (3,), with the index's config.

    ``label`` forces that class's size prior.  ``keep`` (N,) bool over the frame's points:
    the only points the cluster may hold (the camera instance under the click and what the
    camera does not see), so a cluster merged with a neighbour or a wall is split where
    the camera tells them apart.  ``hint``: the camera's class, which tells a vehicle from a
    person but not a car from a van (COCO's "car" is both, its "truck" a pickup too): among
    vehicles the points choose, otherwise the hint's prior shapes the box.  Raises
    :class:`NoObjectError` with a readable reason when there is no object: the click is far
    from every point, on the ground, on a lone point, or on something lower or smaller than
    any object class (a kerb, ground residue, a post).  ``neighbours``: the frame's vehicle boxes
    known so far (the annotator's, or proposals): a cluster too sparse to show its heading takes
    the way they run where they agree (:func:`~latte.oneclick.heading.traffic_heading`).
    """
    if hint is not None and label is None:
        result = one_click(index, click, keep=keep, neighbours=neighbours)
        if hint in VEHICLE_CLASSES and result.shape_class in VEHICLE_CLASSES:
            return result
        return one_click(index, click, label=hint, keep=keep, neighbours=neighbours)
    config = index.config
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
    if keep is not None:
        kept = members[np.asarray(keep, dtype=bool)[index.object_indices[members]]]
        if len(kept) >= config.min_points:
            members = kept
    if len(members) < config.min_points:
        raise NoObjectError(f"only {len(members)} points in the cluster: too few for an object")
    members, backdrop = _without_backdrop(index, members, seed, config)
    if backdrop is not None:  # no repair pools the backdrop back: the frame's points from it on are out
        front = index.points[:, :2] @ backdrop[0] < backdrop[1]
        keep = front if keep is None else front & np.asarray(keep, dtype=bool)
    _refuse_clutter(index, members, config)
    traffic = None
    if neighbours and label not in PEOPLE:  # people go their own ways
        traffic = traffic_heading(neighbours, index.object_xyz[members, :2].mean(axis=0), config)
    if traffic is not None and len(members) < config.heading_prior_points:
        # The footprint searches of a sparse view look the traffic's way too
        config = replace(config, window_heading=(traffic, config.heading_within))
    box, shape, observed = _fit_members(index, members, config, label, traffic)
    prior = config.size_priors.get(shape) if shape in config.vehicles else None
    # A person's size stood on the ground because something nearer hides what is under it: a
    # pedestrian behind a parked car, or a vehicle's roof beyond its own rear window (glass returns
    # nothing), hidden by its own rear.
    stood = shape in PEOPLE and stood_on_ground(index.object_xyz[members], box, config)
    if prior is None and label is None and (len(members) < config.few_points or stood):
        # A handful of points (a far roof, a rear seen through a gap) tells no class, nor a person's
        # top stood on the ground: look for the rest of a vehicle around it, as for a sparse view,
        # and let the pooled points say (a pedestrian's footprint takes no car's part beside it).
        prior = config.size_priors[config.vehicles[0]]
    too_big = prior is not None and max(observed[0] - prior[0], observed[1] - prior[1]) > config.merge_margin
    if too_big:
        # Merged with a wall, a hedge or a neighbour: keep the points of the
        # prior-sized footprint around the click that has free space around it.
        # Free space is free of every point, not only the cluster's: the footprint is scored
        # on the cluster and the points around it.
        pool = np.union1d(members, _around(index, index.object_xyz[seed], prior, config, keep))
        pool, _ = _without_backdrop(index, pool, seed, config)
        inside = np.isin(members, pool[best_window(index.object_xyz[pool], index.object_xyz[seed], prior[:2],
                                                   config)])
        if config.min_points <= np.count_nonzero(inside) < len(members):
            members = members[inside]
            box, shape, observed = _fit_members(index, members, config, label, traffic)
    elif prior is not None and (observed[0] < config.sparse_ratio * prior[0] or shape not in config.vehicles
                                or _only_top(index, members, prior, config)):
        # A sparse view (far, grazing, behind glass): other parts of the object are
        # separate clusters.  Pool the points around it and keep the best footprint.
        pool = np.union1d(members, _around(index, index.object_xyz[members].mean(axis=0), prior, config, keep))
        pool, _ = _without_backdrop(index, pool, seed, config)  # a fence the pool reaches is not pooled
        inside = best_window(index.object_xyz[pool], index.object_xyz[seed], prior[:2], config)
        gathered = np.union1d(members, pool[inside])
        if len(gathered) > len(members):
            fit = _fit_members(index, gathered, config, label, traffic)
            if not stood or (fit[1] in config.vehicles and _reaches_beyond(index, gathered, members, config)):
                members, (box, shape, observed) = gathered, fit
    if shape in (None, "Truck") and label in (None, "Truck") and box.size[0] >= config.truck_length[0]:
        # A long vehicle falls apart where its parts leave a gap (a tractor and its trailer): the
        # clusters in line with it, as wide, join it up to the longest vehicle, where together
        # they are a truck.
        joined = _in_line(index, members, box, config, keep)
        if len(joined) > len(members):
            fit = _fit_members(index, joined, config, label, traffic)
            if fit[1] == "Truck":
                members, (box, shape, observed) = joined, fit
    if shape is None and box.size[0] > config.truck_length[1]:
        raise NoObjectError(
            f"the cluster is {box.size[0]:.1f} m long, longer than any vehicle ({config.truck_length[1]:.0f} m): "
            "a wall, a hedge or a building, not an object", oversized=True)
    return OneClickResult(box=box, point_indices=index.object_indices[members], shape_class=shape)


def _only_top(index: FrameIndex, members: np.ndarray, prior, config: OneClickConfig) -> bool:
    """Whether a cluster is the top of something only: flat (rising less than half its prior's height)
    and high over the road (its lowest point ``low_unseen`` up at least), as a roof seen from above
    is where the beams that graze it leave a gap to the sides below (a dense sensor near a car)."""
    z = index.object_xyz[members, 2]
    lift = float(z.min()) - index.ground_under(index.object_xyz[members, :2].mean(axis=0))
    return float(np.ptp(z)) < 0.5 * prior[2] and lift >= config.low_unseen


def _reaches_beyond(index: FrameIndex, gathered: np.ndarray, members: np.ndarray, config: OneClickConfig) -> bool:
    """Whether the vehicle pooled around a person-sized top stood on the ground (``gathered``, holding
    ``members``) goes on ``beyond_top`` m past it, away from the sensor: the top is then the middle of
    that vehicle (a roof beyond its rear window, hidden below by its own rear), not a pedestrian
    behind a parked car, which has nothing of the car beyond it."""
    rng = index.object_range
    return float(rng[gathered].max() - rng[members].max()) >= config.beyond_top


def _without_backdrop(index: FrameIndex, members: np.ndarray, seed: int,
                      config: OneClickConfig) -> tuple[np.ndarray, tuple[np.ndarray, float] | None]:
    """``members`` less a backdrop they merged with (:func:`~latte.oneclick.backdrop.backdrop_line`),
    and that backdrop's ``(normal, cut)`` (None: none, or too few points in front of it)."""
    split = before_backdrop(index.object_xyz[members, :2], index.object_xyz[seed, :2], config, config.min_points)
    return (members, None) if split is None else (members[split[0]], split[1])


def _around(index: FrameIndex, centre: np.ndarray, prior, config: OneClickConfig,
            keep: np.ndarray | None = None) -> np.ndarray:
    """The object-array positions of the points within the prior's diagonal (plus ``gather_margin``)
    of (3,) ``centre`` that stand ``gather_min_height`` above the ground (no ground residue), and
    that ``keep`` (N,) allows where given."""
    near = index.near(centre, float(np.hypot(prior[0], prior[1])) + config.gather_margin)
    if keep is not None:
        near = near[np.asarray(keep, dtype=bool)[index.object_indices[near]]]
    pts = index.object_xyz[near]
    return near[pts[:, 2] - index.ground_model.ground_z(pts[:, :2]) >= config.gather_min_height]


def _in_line(index: FrameIndex, members: np.ndarray, box: Box3D, config: OneClickConfig,
             keep: np.ndarray | None) -> np.ndarray:
    """``members`` and the points in line with the box's long axis beyond either end: within its
    width and height, at least ``gather_min_height`` above the ground, reached across gaps of at
    most ``line_gap`` m, and no farther than makes the whole ``truck_length[1]`` long; a part
    lower than ``line_min_height`` of the cluster's own height is something else, unless the
    highest beam cut its top too."""
    length = box.size[0]
    reach = config.truck_length[1] - length
    if reach <= 0:
        return members
    near = index.near(np.asarray(box.center), length / 2 + reach + 1.0)
    if keep is not None:
        near = near[np.asarray(keep, dtype=bool)[index.object_indices[near]]]
    xyz = index.object_xyz[near]
    local = box.to_local(xyz)
    band = np.flatnonzero((np.abs(local[:, 1]) <= box.size[1] / 2 + config.line_margin)
                          & (np.abs(local[:, 2]) <= box.size[2] / 2 + config.line_margin))
    band = band[xyz[band, 2] - index.ground_model.ground_z(xyz[band, :2]) >= config.gather_min_height]
    along = local[band, 0]
    rise = local[band, 2] + box.size[2] / 2  # above the box's bottom
    own = box.to_local(index.object_xyz[members])
    mine = own[:, 0]
    tall = config.line_min_height * float(own[:, 2].max() + box.size[2] / 2)
    lo, hi = float(mine.min()), float(mine.max())
    for sign in (1.0, -1.0):  # walk each end outwards over the gaps
        start = hi if sign > 0 else -lo
        ahead = np.sort(along[along * sign > start] * sign)
        end = start
        for x in ahead:
            if x - end > config.line_gap or (x - (-lo if sign > 0 else hi)) > config.truck_length[1]:
                break
            end = x
        part = (along * sign > start) & (along * sign <= end)
        if not part.any() or (rise[part].max() < tall
                              and not reaches_top_beam(xyz[band[part]], index.top_elevation, config)):
            continue  # nothing there, or lower than a part of this vehicle (a car parked behind a truck)
        if sign > 0:
            hi = end
        else:
            lo = -end
    extra = near[band][(along >= lo) & (along <= hi)]
    return np.union1d(members, extra)


def _refuse_clutter(index: FrameIndex, members: np.ndarray, config: OneClickConfig) -> None:
    """Raise :class:`NoObjectError` for a cluster lower or smaller than the smallest object class."""
    xyz = index.object_xyz[members]
    ground = index.ground_model.ground_z(xyz[:, :2])
    rise = float(np.max(xyz[:, 2] - ground))
    if rise < config.min_object_top:
        raise NoObjectError(f"the cluster rises only {rise:.2f} m above the ground: a kerb or ground residue, "
                            "not an object")
    small = smaller_than_any_object(xyz, config)
    if small is not None:
        raise NoObjectError(f"the cluster is only {small[0]:.2f} m across and {small[1]:.2f} m high: smaller "
                            "than any object")


def fit_on_index(index: FrameIndex, xyz: np.ndarray, config: OneClickConfig, label: str | None,
                 traffic: float | None = None) -> tuple[Box3D, str | None]:
    """:func:`~latte.oneclick.boxfit.fit_box` of a cluster's (K, 3) points on the road under them and
    with the frame's rays; fewer than ``heading_prior_points``, not a person's (asked for or fitted:
    people go their own ways), they run the ``traffic``'s way where that is known."""
    ground_z = index.ground_under(xyz[:, :2].mean(axis=0))
    along = traffic if len(xyz) < config.heading_prior_points and label not in PEOPLE else None
    box, shape = fit_box(xyz, ground_z, config, label, top_elevation=index.top_elevation, rays=index,
                         along_yaw=along)
    if along is not None and shape in PEOPLE:  # the traffic's way is no prior for them
        box, shape = fit_box(xyz, ground_z, config, label, top_elevation=index.top_elevation, rays=index)
    if (label or shape) in VEHICLE_CLASSES:  # a vehicle's box faces its front (KITTI's convention)
        box, _ = facing(box, xyz, config)
    return box, shape


def _fit_members(
    index: FrameIndex, members: np.ndarray, config: OneClickConfig, label: str | None, traffic: float | None = None
) -> tuple[Box3D, str | None, tuple[float, float]]:
    """The box of the cluster ``members``, the class that shaped it and the footprint its points span;
    too sparse to show a heading, it runs the ``traffic``'s way where that is known."""
    xyz = index.object_xyz[members]
    box, shape = fit_on_index(index, xyz, config, label, traffic)
    local = box.to_local(xyz)
    observed = np.ptp(local[:, :2], axis=0)
    return box, shape, (float(observed[0]), float(observed[1]))
