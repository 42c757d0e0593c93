"""Re-finding a tracked object in a frame: a one-click re-fit sized to the track's box, seeded by the
points in and near its prediction, that must stay near the prediction; the checks that tell a fit
of part of the object (the rest hidden, or merged with a neighbour) from the object moved."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from latte.geometry import Box3D, footprints_apart, within
from latte.oneclick import FrameIndex, NoObjectError, OneClickConfig, one_click
from latte.oneclick.boxfit import fit_box
from latte.oneclick.boxquery import outside, rays_cross
from latte.oneclick.shape import shows_top_only
from latte.tracking.config import TrackingConfig
from latte.tracking.kalman import align_yaw


def points_in(index: FrameIndex, box: Box3D, margin: float = 0.0) -> int:
    """How many of the frame's non-ground points lie in ``box`` grown by ``margin`` on every side."""
    return len(index.in_box(box, margin))


def _left_part_hidden(index: FrameIndex, predicted: Box3D, fitted: Box3D, config: TrackingConfig) -> bool:
    """Whether the strip of ``predicted`` that ``fitted`` leaves (along the axis it slid on) is hidden
    from the sensor: most of the frame's points in its directions lie nearer than it does (the
    object's own points aside, but for those seen through the strip: they say it is in view)."""
    local = predicted.to_local(np.asarray([fitted.center]))[0]
    axis = int(np.argmax(np.abs(local[:2])))
    shift = float(local[axis])
    if abs(shift) < config.hidden_strip:
        return False
    half = np.asarray(predicted.size) / 2
    lo, hi = -half.copy(), half.copy()
    if shift > 0:  # the fit slid towards +axis: the strip is at the prediction's -axis end
        hi[axis] = -half[axis] + shift
    else:
        lo[axis] = half[axis] + shift
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    world = corners @ predicted.rotation().T + np.asarray(predicted.center)
    azimuth = np.arctan2(world[:, 1], world[:, 0])
    if np.ptp(azimuth) > np.pi:  # the strip straddles the sensor's back: not worth the trouble
        return False
    reach = np.hypot(world[:, 0], world[:, 1])
    elevation = np.arctan2(world[:, 2], reach)
    xyz = index.in_directions(float(azimuth.min()), float(azimuth.max()), float(elevation.min()),
                              float(elevation.max()))
    # The object itself hides nothing of where it was; where its rays crossed the strip it was
    # seen through (it moved away from the sensor, leaving the strip in plain view and empty).
    # (Through its inside, config.strip_inset in from its other sides: a ray to a point on the
    # object's face beside the strip grazes it.)
    inset = np.full(3, config.strip_inset)
    inset[axis] = 0.0
    own = fitted.contains(xyz, margin=0.1)
    sensor = predicted.to_local(np.zeros((1, 3)))[0]
    own[own] = ~rays_cross(predicted.to_local(xyz[own]) - sensor, lo + inset - sensor, hi - inset - sensor)
    xyz = xyz[~own]
    if len(xyz) < config.min_points:
        return False  # nothing seen that way: no evidence either way
    return bool(np.mean(np.hypot(xyz[:, 0], xyz[:, 1]) < reach.min() - config.hidden_strip) >= 0.5)


def _left_part_occupied(xyz: np.ndarray, predicted: Box3D, fitted: Box3D, config: TrackingConfig) -> bool:
    """Whether the part of ``predicted`` that ``fitted`` leaves holds points still, of the (M, 3)
    ``xyz`` around it that no other track's box holds: an object of the track's size cannot have
    moved off points of its own, so the fit took in something beside it (a pole, a facade) rather
    than the object moving."""
    shift = float(np.hypot(fitted.center[0] - predicted.center[0], fitted.center[1] - predicted.center[1]))
    if shift < config.hidden_strip:
        return False
    left = predicted.contains(xyz) & ~fitted.contains(xyz, margin=config.occupied_margin)
    inside = int(np.count_nonzero(fitted.contains(xyz)))
    return int(np.count_nonzero(left)) >= max(config.occupied_points, config.occupied_share * inside)


def _prediction_holds(predicted: Box3D, fitted: Box3D, members: np.ndarray, config: TrackingConfig) -> bool:
    """Whether ``predicted`` holds ``prediction_holds`` of the (K, 3) object points that the re-fit
    box (at the prediction's size) holds, both grown by ``holds_margin``: the points on a face lie
    on the box's side, half of them just outside by noise."""
    inside_fit = np.count_nonzero(Box3D(fitted.center, predicted.size, fitted.yaw).contains(
        members, margin=config.holds_margin))
    inside = np.count_nonzero(predicted.contains(members, margin=config.holds_margin))
    return bool(inside >= config.prediction_holds * inside_fit)


def _edge_on_follows_prediction(fitted: Box3D, predicted: Box3D, members: np.ndarray,
                                config: TrackingConfig) -> Box3D:
    """Along an axis whose faces the sensor sees edge-on (a car side-on: its ends), the points do
    not say where the box lies within what they allow (sparse, both ends may be short): there
    the box stays as near the prediction as holding the points lets it.  Along an axis whose near
    face is seen squarely the fit's place stands (it lies on that face)."""
    yaw = fitted.yaw
    axes = np.array([[np.cos(yaw), np.sin(yaw)], [-np.sin(yaw), np.cos(yaw)]])
    coords = members[:, :2] @ axes.T
    lo, hi = coords.min(axis=0), coords.max(axis=0)
    centre = axes @ np.asarray(fitted.center[:2])  # also the line of sight to it (the sensor at the origin)
    view = np.abs(centre) / max(float(np.hypot(*centre)), 1e-6)
    goal = axes @ np.asarray(predicted.center[:2])
    size = np.asarray(fitted.size[:2])
    out = centre.copy()
    for k in range(2):
        if view[k] >= config.edge_on_view:
            continue
        low, high = hi[k] - size[k] / 2, lo[k] + size[k] / 2  # centres whose box holds the points
        out[k] = (low + high) / 2 if low > high else float(np.clip(goal[k], low, high))
    xy = axes.T @ out
    return Box3D((float(xy[0]), float(xy[1]), fitted.center[2]), fitted.size, fitted.yaw)


def refit(index: FrameIndex, predicted: Box3D, label: str | None, config: TrackingConfig,
          reach: float | None = None, taken: list[Box3D] | None = None) -> Box3D | None:
    """Re-find the object near a predicted box on the target frame's points; None when it is not there.

    Only the points of a region around the prediction take part (the re-fit cannot
    wander into walls or neighbours), evenly thinned where dense.  ``reach`` (m): how far
    along its heading the object may be from the prediction (a track without a velocity:
    as far as its class moves in the time since); None for a track whose velocity is
    known.  ``taken``: other tracks' boxes in this frame, whose points this one may not take.
    """
    if len(index.object_xyz) == 0:
        return None
    taken = list(taken or ())
    # The track's own size is the prior: a verified size carries over, not the class average; and
    # the footprint repairs search no heading the re-fit would refuse.
    turned = max(predicted.size[:2]) >= config.small_object
    shape = label if label is not None else config.unlabelled_shape
    sized = replace(config.oneclick, size_priors={**config.oneclick.size_priors, shape: predicted.size},
                    voxel=max(config.oneclick.voxel, config.refit_voxel),
                    window_heading=(predicted.yaw, config.max_turn) if turned else None)
    quick = _quick_refit(index, predicted, shape, sized, config, taken, reach)
    if quick is not None:
        fitted, members, around = quick
        return _settle(index, predicted, fitted, members, shape, config, around)
    margin = config.region_margin
    along = config.search_margin if reach is None else reach
    across = config.search_margin if reach is None else min(reach, config.lateral_reach)
    region = Box3D(predicted.center, (predicted.size[0] + 2 * (along + margin),
                                      predicted.size[1] + 2 * (across + margin), predicted.size[2] + 1.0),
                   predicted.yaw)
    near, region_xyz, coords = _region(index, predicted, region, taken)
    grown = np.asarray(predicted.size) / 2 + (along, across, config.search_margin)
    seeds = near[within(coords, grown)]
    if len(seeds) < config.min_points:
        return None
    keep = near[:: max(1, -(-len(near) // config.max_refit_points))]
    # (No ground points: its boxes stand on the ground planes, as the quick re-fit's do.  Standing every
    # re-fit on the frame's road, as one-click's boxes stand, re-found 14 of the raw drive's 16 vehicles
    # at frame 29 instead of 15, and 7 of 9 reference boxes tracked 0 -> 20 instead of 8.)
    local = FrameIndex(index.points[index.object_indices[keep]], np.zeros(len(keep), dtype=bool),
                       index.ground_model, sized, sensor=index.sensor)
    # Far and sparse, an object falls apart into clusters (a bonnet, a cabin): the re-fit starts
    # from the seed points' clusters nearest the prediction and keeps the box, of the track's
    # size, that holds the most of them.
    seed_xyz = index.object_xyz[seeds]
    order = np.argsort(np.linalg.norm(seed_xyz - np.asarray(predicted.center), axis=1))
    tried = np.zeros(len(index.object_xyz), dtype=bool)
    best, best_key = None, None
    limit = config.max_refit_shift if reach is None else reach + config.search_margin
    for _ in range(config.refit_starts):
        untried = order[~tried[seeds[order]]]  # nearest the prediction first
        if not len(untried):
            break
        k = untried[0]
        try:
            result = one_click(local, seed_xyz[k], label=shape)
        except NoObjectError:
            tried[seeds[k]] = True
            continue
        tried[keep[local.object_position[result.point_indices]]] = True
        tried[seeds[k]] = True
        fitted = result.box
        # Seeds the box holds start nothing new (thinned out of the region, a stray point snaps to it).
        tried[seeds[fitted.contains(seed_xyz)]] = True
        shift = float(np.hypot(fitted.center[0] - predicted.center[0], fitted.center[1] - predicted.center[1]))
        turn = abs(align_yaw(fitted.yaw, predicted.yaw) - predicted.yaw)  # a box's heading is mod pi
        if shift > limit or (turn > config.max_turn and max(predicted.size[:2]) >= config.small_object):
            continue  # not the object: too far, or turned further than it can (a face read as the wrong side)
        held = int(np.count_nonzero(Box3D(fitted.center, predicted.size, fitted.yaw).contains(seed_xyz)))
        # The nearest cluster's box stands unless another holds clearly more of the points.
        if best_key is None or held >= config.refit_better * best_key + config.refit_better_points:
            best, best_key, members = fitted, held, local.points[result.point_indices, :3]
        if held >= config.refit_enough * len(seeds):
            break  # it holds most of what is there: no other start can beat it
    if best is None:
        return None
    return _settle(index, predicted, best, members, shape, config, region_xyz)


def _region(index: FrameIndex, predicted: Box3D, region: Box3D,
            taken: list[Box3D]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The object-array positions of the frame's non-ground points in ``region`` (a box on the
    prediction's axes) that none of ``taken`` holds, those points (M, 3) and their coordinates in
    the prediction's axes (M, 3)."""
    near = index.in_box(region)
    xyz = index.object_xyz[near]
    free = outside(xyz, [other for other in taken if not footprints_apart(other, region)])
    near, xyz = near[free], xyz[free]
    # Every test is against the prediction's axes: its coordinates are computed once.
    return near, xyz, predicted.to_local(xyz)


def _quick_refit(index: FrameIndex, predicted: Box3D, shape: str, sized: OneClickConfig, config: TrackingConfig,
                 taken: list[Box3D], reach: float | None) -> tuple[Box3D, np.ndarray, np.ndarray] | None:
    """The box fitted to the points in the prediction grown by ``quick_gate`` (``taken``'s aside),
    with those points (K, 3) and the points around it (M, 3, see :func:`_settle`), where the object
    stands clear in free space around the fit; else None.  ``reach``: that of a track without a
    velocity (see :func:`refit`), whose prediction is where it was; its fit stands only where the
    object is still there (see ``TrackingConfig.quick_still``)."""
    half = np.asarray(predicted.size) / 2
    band_along = config.quick_band if reach is None else max(config.quick_band, reach)
    # Wide enough for the band around any box the checks below let stand (one face seen, the box
    # grown away from it): a box whose band reaches out of it leaves the decision to the full re-fit.
    margin = config.quick_gate + config.quick_grow + config.quick_hold
    region = Box3D(predicted.center, (predicted.size[0] + 2 * (margin + band_along),
                                      predicted.size[1] + 2 * (margin + config.quick_band),
                                      predicted.size[2] + 1.0), predicted.yaw)
    _, xyz, coords = _region(index, predicted, region, taken)
    gated = within(coords, half + config.quick_gate)
    # Beside the prediction, what lies low is a kerb or ground residue, not the object (as in the band).
    clear = coords[:, 2] >= config.quick_clear - half[2]
    gated &= within(coords, half) | clear
    members = xyz[gated]
    if len(members) < config.quick_points:
        return None
    if reach is not None:
        # The band along the heading will hold what stands beyond either end: where it is plain
        # already (a neighbour in a row, or the object moved), the fit is not worth making.
        along = np.abs(coords[:, 0])
        beyond = (along > half[0] + config.quick_gate + config.quick_grow) & (along <= half[0] + reach) & (
            np.abs(coords[:, 1]) <= half[1]) & clear & (coords[:, 2] <= half[2])
        if np.count_nonzero(beyond) > max(config.quick_band_points, config.quick_band_share * len(members)):
            return None
    ground_z = float(index.ground_model.ground_z(members[:, :2].mean(axis=0, keepdims=True))[0])
    fitted, _ = fit_box(members, ground_z, sized, shape, top_elevation=index.top_elevation, rays=index,
                        near_yaw=(predicted.yaw, config.quick_turn))
    turn = abs(align_yaw(fitted.yaw, predicted.yaw) - predicted.yaw)
    if turn >= config.quick_turn - np.pi / 2 / sized.yaw_steps and max(predicted.size[:2]) >= config.small_object:
        return None  # turned as far as the search went, or a face read as the wrong side: the full re-fit decides
    if np.any(np.subtract(fitted.size, predicted.size) > config.quick_grow):
        return None  # much bigger than the track's object: merged with something
    box = Box3D(fitted.center, tuple(np.maximum(fitted.size, predicted.size)), fitted.yaw)
    if not np.all(box.contains(members, margin=config.quick_hold)):
        return None  # more points than the box holds: something beside it
    if reach is not None and np.hypot(*np.subtract(fitted.center[:2], predicted.center[:2])) > config.quick_still:
        return None  # it moved: the full re-fit searches its reach
    outer = Box3D(box.center, (box.size[0] + 2 * band_along, box.size[1] + 2 * config.quick_band, box.size[2]),
                  box.yaw)
    if not np.all(region.contains(outer.corners(), margin=1e-6)):
        return None  # the band reaches out of the region: its points were not all looked at
    bottom = box.center[2] - box.size[2] / 2 + config.quick_clear
    band = outer.contains(xyz) & ~box.contains(xyz, margin=config.quick_hold)
    if np.count_nonzero(band & (xyz[:, 2] > bottom)) > max(config.quick_band_points,
                                                           config.quick_band_share * len(members)):
        return None  # something beside it, or the object reaches out of the gate
    return fitted, members, xyz


def _settle(index: FrameIndex, predicted: Box3D, fitted: Box3D, members: np.ndarray, shape: str,
            config: TrackingConfig, region_xyz: np.ndarray) -> Box3D:
    """Where the re-fit box ``fitted`` (its object's (K, 3) points ``members``, fitted as ``shape``)
    leaves the track: at the prediction, or at the fit, along the axes its points tell.
    ``region_xyz``: the points around the prediction that no other track's box holds."""
    # A box placed by the faces it sees slides where a face is hidden (a parked car behind covers a
    # van's rear): where the prediction holds the object's points as well, it is the better place.
    # Not so a box placed around a top that stands over the object's middle (a rider whose bicycle
    # a parked car hides, see fit_box): it moves with its points, which any longer box holds.
    ground_z = float(index.ground_model.ground_z(members[:, :2].mean(axis=0, keepdims=True))[0])
    centred = shows_top_only(shape, float(members[:, 2].min()), ground_z, config.oneclick)
    holds = not centred and _prediction_holds(predicted, fitted, members, config)
    # Seen once, the prediction is the old place; it stands only where the part of it the fit
    # left is hidden from the sensor by something nearer (a parked car behind a van): where that
    # part is in plain view and empty, the object has moved.  And for every track it stands where
    # that part still holds points (the fit took in a pole or a facade beside the object).
    if (holds and _left_part_hidden(index, predicted, fitted, config)) or \
            _left_part_occupied(region_xyz, predicted, fitted, config):
        fitted = Box3D(predicted.center, fitted.size, align_yaw(fitted.yaw, predicted.yaw))
    else:
        fitted = _edge_on_follows_prediction(fitted, predicted, members, config)
    if max(predicted.size[:2]) < config.small_object:
        # A pedestrian's points say nothing about its heading: keep the track's.
        return Box3D(fitted.center, fitted.size, predicted.yaw)
    return Box3D(fitted.center, fitted.size, align_yaw(fitted.yaw, predicted.yaw))
