"""Propagate a frame's boxes into another frame: predict, re-find on the points, update.

For each track: its filter is built from the track's saved boxes (so the state
survives restarts and jumps), then predicted to the target frame's time.  A box
already in the target frame that is the track's object takes the track instead of
being duplicated (:mod:`latte.tracking.associate`).
Otherwise the object is re-found as LATTE does: the non-ground points in and near
the predicted box seed a one-click re-fit sized to the track's box; the fit must
stay near the prediction.  A track whose object cannot be re-found keeps its
predicted box, marked ``attributes.predicted`` and unverified, never passed off as a
verified box, where the frame has points there; where it has (almost) none the object
is hidden or out of view: the track gets no box in that frame (nothing to annotate
there) and is reported as hidden with its prediction, so that it can be looked for
again in the next frames.
"""

from __future__ import annotations

import math
import uuid
from dataclasses import dataclass, field, replace

import numpy as np

from latte.annotation import BoxAnnotation
from latte.geometry import Box3D, bev_iou, footprints_apart, within
from latte.oneclick import FrameIndex, NoObjectError, OneClickConfig, one_click
from latte.oneclick.boxfit import fit_box
from latte.oneclick.boxquery import outside, rays_cross
from latte.oneclick.shape import shows_top_only
from latte.tracking.associate import associate
from latte.tracking.kalman import BoxTrack, KalmanConfig, align_yaw


@dataclass(frozen=True)
class TrackingConfig:
    """Propagation settings."""

    frame_period: float = 0.1  # s between frames (KITTI records at 10 Hz)
    history_frames: int = 5  # a track's filter is built from its boxes in this many earlier frames
    revive_frames: int = 10  # a track hidden in the frames since (no box there) is looked for this long
    stale_after: float = 0.15  # s: a track last seen longer ago searches as far as its filter's uncertainty
    search_margin: float = 0.5  # m: points this far outside the predicted box may seed the re-fit
    region_margin: float = 1.5  # m: the re-fit sees only the points within the prediction grown by this...
    max_refit_points: int = 4000  # ...evenly thinned to at most this many (thinner, a near car falls apart)
    refit_voxel: float = 0.1  # m: the re-fit's clusters grow over cells this big (see latte.oneclick.cluster)
    max_refit_shift: float = 1.5  # m: a re-fit farther than this from the prediction is not the object
    associate_distance: float = 2.0  # m: an existing box this near a prediction is that track
    duplicate_iou: float = 0.3  # BEV IoU: a box of another track on a prediction is the same object
    min_points: int = 5  # fewer points in and near the prediction and the object is not re-found
    hidden_points: int = 3  # fewer non-ground points than this in the prediction, grown by hidden_margin,
    hidden_margin: float = 0.3  # and the object is hidden or out of view: no box for it in this frame
    refit_starts: int = 3  # clusters near the prediction a re-fit starts from; a later one's box replaces the
    refit_better: float = 1.3  # first's when it holds this many times as many of the points near the
    refit_better_points: int = 5  # prediction, and this many more
    refit_enough: float = 0.6  # a box holding this share of them ends the search
    prediction_holds: float = 0.98  # a prediction holding this share of what the re-fit box holds stays put
    holds_margin: float = 0.1  # m: (both boxes grown by this: a face's points lie half out by noise)
    # With proposals, an object that entered the frame is added when its proposal is scored at least
    # new_object_score, holds new_object_points (fainter ones wait until they are better seen: a box
    # on 20 points is mostly wrong and the next frames show more), and no box there covers more than
    # new_object_overlap of the smaller footprint or has its centre within new_object_distance (m).
    new_object_score: float = 0.5
    new_object_points: int = 30
    new_object_overlap: float = 0.1
    new_object_distance: float = 1.0
    hidden_strip: float = 0.15  # m: a fit this far from a single keyframe's box may have slid off a hidden face
    strip_inset: float = 0.2  # m: (the object's own rays through the strip, this far in from its sides, see it)
    # ...or taken in something beside the object: where the part of the old box it left still holds
    # occupied_points, and occupied_share of what the fit holds, (occupied_margin m clear of the fit),
    # the object is where it was.
    occupied_points: int = 5
    occupied_share: float = 0.05
    occupied_margin: float = 0.1
    small_object: float = 1.0  # m: footprints smaller than this keep the track's heading
    max_turn: float = 0.6  # rad: a larger one's re-fit turned further than this from the prediction is not it
    edge_on_view: float = 0.5  # an axis along which the line of sight runs less than this share is seen
    #                            edge-on: there the re-fit stays near the prediction (within what the points allow)
    # A track seen once has no velocity: it may have moved as far as its class can in the time
    # since (m/s; 10 Hz frames: a car up to 3 m a frame), along its heading, little across it.
    max_speed: dict[str, float] = field(default_factory=lambda: {
        "Car": 30.0, "Van": 30.0, "Truck": 25.0, "Tram": 20.0, "Cyclist": 10.0,
        "Pedestrian": 3.0, "Person_sitting": 1.0, "Misc": 3.0})
    unknown_speed: float = 15.0  # m/s: an unlabelled track's
    lateral_reach: float = 0.6  # m: how far across its heading an object without a velocity may have moved
    # The re-fit of an unlabelled track is sized by the track's own box under this class's name
    # (the name only says that the vehicle repairs of one-click apply).
    unlabelled_shape: str = "Car"
    # A track with a velocity is first re-fitted on the points in its prediction grown by quick_gate
    # (m) alone, without growing clusters (those beside the prediction lower than quick_clear above
    # its bottom aside: a kerb, ground residue).  That fit stands only where the object stands clear: at
    # least quick_points, every one in the fitted box grown by quick_hold (m), at most
    # quick_band_points (or quick_band_share of them) in a band quick_band (m) wide around it
    # (quick_clear m above its bottom: kerbs and ground residue aside), the box at most quick_grow
    # (m) bigger than the track's on any side and turned less than quick_turn (rad: how far from
    # the track's heading it searches).  Anywhere else (a wall, a neighbour) the full re-fit runs.
    # A track without a velocity (seen once, or unseen for a while) is re-fitted so too where its
    # object is still there: the fit within quick_still (m) of the prediction, and its band along
    # the heading as long as the object may have moved (an object that moved further than the gate
    # shows only part of itself in it, and what is beyond the gate may be as far as that, past an
    # unseen stretch); one that moved is searched for as far as it may have gone.
    quick_gate: float = 0.4
    quick_band: float = 0.3
    quick_band_points: int = 2
    quick_band_share: float = 0.02
    quick_clear: float = 0.3
    quick_hold: float = 0.1
    quick_points: int = 10
    quick_grow: float = 0.5
    quick_turn: float = 0.26
    quick_still: float = 0.2
    # In the world frame (ego motion compensated), a person or a cyclist whose boxes moved at least
    # motion_distance (m) over its history, moving at motion_speed (m/s) or more, faces the way it
    # goes: its points barely tell (a walker is as wide as long; a bicycle's few points are no L-shape).
    motion_heading: tuple[str, ...] = ("Pedestrian", "Cyclist", "Person_sitting")
    motion_speed: float = 0.5
    motion_distance: float = 0.4
    kalman: KalmanConfig = field(default_factory=KalmanConfig)
    oneclick: OneClickConfig = field(default_factory=OneClickConfig)


@dataclass
class PropagationResult:
    """The target frame's boxes (existing ones first, with track ids) and notes for the user."""

    boxes: list[BoxAnnotation]
    refound: int = 0
    predicted: int = 0
    associated: int = 0
    merged: int = 0  # predictions that met a box of another track there (the same object): no second box
    notes: list[str] = field(default_factory=list)
    hidden: dict[int, Box3D] = field(default_factory=dict)  # tracks with no points where predicted: their prediction
    source_track_ids: dict[str, int] = field(default_factory=dict)  # source boxes given a track id: box id -> id
    base: list[BoxAnnotation] = field(default_factory=list)  # the target frame's saved boxes it was made from


def build_track(history: list[tuple[float, Box3D]], config: TrackingConfig) -> BoxTrack:
    """A filter fed with a track's (time, box) observations, oldest first, facing the way the newest
    box faces (an annotator who turned the track's box turned the track)."""
    ordered = sorted(history, key=lambda item: item[0])
    (t0, first), *rest = ordered
    track = BoxTrack(first, t0, config.kalman)
    for time, box in rest:
        track.observe(box, time)
    track.face(ordered[-1][1].yaw)
    return track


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


def _heading_from_motion(track: BoxTrack, history: list[tuple[float, Box3D]], yaw: float,
                         config: TrackingConfig) -> float:
    """The direction ``track`` moves in, where its ``history``'s boxes moved at least
    ``motion_distance`` from the first to the last and its filter moves at ``motion_speed`` or more
    (a person or a cyclist faces the way it goes); else ``yaw``."""
    if len(history) < 2 or track.speed < config.motion_speed:
        return yaw
    (_, first), *_, (_, last) = sorted(history, key=lambda item: item[0])
    if math.dist(first.center[:2], last.center[:2]) < config.motion_distance:
        return yaw
    return math.atan2(float(track.kf.x[8]), float(track.kf.x[7]))


def propagate(
    tracks: dict[int, tuple[BoxAnnotation, list[tuple[float, Box3D]]]],
    target_time: float,
    index: FrameIndex,
    existing: list[BoxAnnotation],
    config: TrackingConfig = TrackingConfig(),
    world: bool = False,
) -> PropagationResult:
    """Carry tracks into the target frame.

    ``tracks``: track id -> (its latest box annotation, its (time, box) history in the
    target frame's LiDAR frame).  ``existing``: boxes already in the target frame.  ``world``:
    the histories were moved through the frames' poses (ego motion compensated), so a track's
    velocity is its own: a moving person or cyclist heads where it goes (``motion_heading``).
    """
    predictions = {tid: (ann, build_track(history, config)) for tid, (ann, history) in tracks.items()}
    predicted = {tid: track.predict(target_time) for tid, (_, track) in predictions.items()}
    matched = associate(existing, predicted, set(tracks), config.associate_distance, config.duplicate_iou)
    result = PropagationResult(boxes=matched.boxes, associated=matched.associated, merged=matched.merged,
                               notes=list(matched.notes))
    taken = matched.taken
    # Tracks with a velocity first (they know where to look), then by distance: two tracks never
    # take the same points.
    held: list[Box3D] = []
    done: set[int] = set()  # tracks refitted already (their boxes are in held where re-found)
    order = sorted((t for t in predicted if t not in taken),
                   key=lambda t: (len(tracks[t][1]) < 2, float(np.hypot(*predicted[t].center[:2]))))
    for tid in order:
        ann, track = predictions[tid]
        history = tracks[tid][1]
        reach = None
        gap = abs(target_time - max(time for time, _ in history))
        fastest = config.max_speed.get(ann.label, config.unknown_speed) * gap
        if len(history) < 2:
            reach = fastest
        elif gap > config.stale_after:
            # Unseen for a while (hidden, or not re-found): it may be as far from the prediction as
            # the filter's uncertainty says (3 sigma of the predicted centre), at most as far as its
            # class moves in that time.
            spread = 3.0 * float(np.sqrt(np.linalg.eigvalsh(track.kf.P[:2, :2]).max()))
            reach = min(fastest, max(spread, config.search_margin))
        # Nor the points inside another track's prediction that is clear of this one's (a parked
        # car's neighbours in the row): overlapping predictions (two cars passing) share theirs.
        others = [predicted[o] for o in order if o != tid and o not in done
                  and bev_iou(predicted[o], predicted[tid]) == 0.0]
        fitted = refit(index, predicted[tid], ann.label, config, reach, held + others)
        done.add(tid)
        if fitted is not None:
            held.append(Box3D(fitted.center, tuple(s + 0.2 for s in fitted.size), fitted.yaw))
        if fitted is None and points_in(index, predicted[tid], config.hidden_margin) < config.hidden_points:
            result.hidden[tid] = predicted[tid]
            result.notes.append(f"track {tid} ({ann.label or 'no label'}) has no points where it is predicted "
                                "(hidden or out of view): no box in this frame")
            continue
        if fitted is None:
            box, is_predicted = Box3D(predicted[tid].center, ann.box.size, predicted[tid].yaw), True
            result.predicted += 1
            result.notes.append(f"track {tid} ({ann.label or 'no label'}) not re-found: its predicted box is kept")
        else:
            corrected = track.update(fitted)
            yaw = corrected.yaw
            if world and ann.label in config.motion_heading:
                yaw = _heading_from_motion(track, history, yaw, config)
            # A rigid object keeps its size: the track's latest box's (an annotator's correction stays, never
            # shrunk to the points seen); position and heading follow the fit.
            box, is_predicted = Box3D(corrected.center, ann.box.size, yaw), False
            result.refound += 1
        result.boxes.append(BoxAnnotation(
            id=f"t{tid}-{uuid.uuid4().hex[:8]}", box=box, label=ann.label, track_id=tid, source="tracked",
            verified=False, attributes={"predicted": is_predicted},
        ))
    return result
