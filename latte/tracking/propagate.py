"""Propagate a frame's boxes into another frame: predict, re-find on the points, update.

For each track: its filter is built from the track's saved boxes (so the state
survives restarts and jumps), then predicted to the target frame's time.  A box
already in the target frame that is the track's object takes the track instead of
being duplicated (:mod:`latte.tracking.associate`).
A rigid object whose points the frame before holds is followed by them: registered from the
prediction (:mod:`latte.tracking.register`), or, for a track seen once whose points do not plainly
find their place where it was, slid over its reach first (:mod:`latte.tracking.slide`).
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
from latte.geometry import Box3D, bev_iou, wrap_angle
from latte.oneclick import FrameIndex
from latte.tracking.associate import associate
from latte.tracking.config import DEFAULT_TRACKING, TrackingConfig
from latte.tracking.kalman import BoxTrack, align_yaw
from latte.tracking.refit import points_in, refit
from latte.tracking.register import register
from latte.tracking.slide import slide


@dataclass
class PropagationResult:
    """The target frame's boxes (existing ones first, with track ids) and notes for the user."""

    boxes: list[BoxAnnotation]
    refound: int = 0
    registered: int = 0  # of the re-found, those followed by their own points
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
    config: TrackingConfig = DEFAULT_TRACKING,
    world: bool = False,
    shapes: dict[int, tuple[Box3D, np.ndarray, np.ndarray]] | None = None,
    verified: dict[int, BoxAnnotation] | None = None,
) -> PropagationResult:
    """Carry tracks into the target frame.

    ``tracks``: track id -> (its latest box annotation, its (time, box) history in the
    target frame's LiDAR frame).  ``existing``: boxes already in the target frame.  ``world``:
    the histories were moved through the frames' poses (ego motion compensated), so a track's
    velocity is its own: a moving person or cyclist heads where it goes (``motion_heading``).
    ``shapes``: track id -> (its latest box, the (K, 3) points that box held, the (M, 3) points
    beside it), all in the target frame's coordinates where they were: such a track is followed by
    registering its points
    (:mod:`latte.tracking.register`: the box keeps its size, its place on its points and its
    direction), and re-fitted only where they do not find their place.  ``verified``: track id -> the
    verified box the track goes on from (its latest box where that is verified, by default).
    """
    predictions = {tid: (ann, build_track(history, config)) for tid, (ann, history) in tracks.items()}
    predicted = {tid: track.predict(target_time) for tid, (_, track) in predictions.items()}
    matched = associate(existing, predicted, set(tracks), config.associate_distance, config.duplicate_iou)
    result = PropagationResult(boxes=matched.boxes, associated=matched.associated, merged=matched.merged,
                               notes=list(matched.notes))
    taken = matched.taken
    if verified is None:
        verified = {tid: ann for tid, (ann, _) in tracks.items() if ann.verified}
    _follow_verified(result, verified, predicted)
    # Tracks with a velocity first (they know where to look), then by distance: two tracks never
    # take the same points.
    held: list[Box3D] = []
    refine = replace(config.register, start_radius=config.slide.refine_radius)  # from a slide's best shift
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
        shape = shapes.get(tid) if shapes is not None and registers(ann.box, config) else None
        registered = fitted = None
        if shape is not None:  # follow its points from the prediction
            registered = register(shape[1], shape[0], predicted[tid], index, held + others, config=config.register)
            if reach is not None and registered is not None and not registered.plainly_there(config.register,
                                                                                                 shape[2]):
                registered = None  # without a velocity: it stands only where the object plainly is
        if registered is None and shape is not None and reach is not None:
            # Seen once (or not for a while): where its points slid over its reach fit best and clear
            # of all other places, it went; registered from there, it stands where its points found
            # their place.  Else the re-fit searches the reach.
            start = slide(shape[1], shape[0], predicted[tid], index, min(reach, config.slide_reach),
                          min(reach, config.lateral_reach), config.register.low_cut, held + others, config.slide)
            if start is not None:
                registered = register(shape[1], shape[0], start, index, held + others, config=refine)
                if registered is not None and registered.inliers < config.register.still_inliers:
                    registered = None
        if registered is None:
            fitted = refit(index, predicted[tid], ann.label, config, reach, held + others)
            # Found: its points say where its box sits.  Not so for a track without a velocity that
            # moved (its old points slide along a side seen flat).
            if fitted is not None and shape is not None and reach is None:
                start = Box3D(fitted.center, predicted[tid].size, align_yaw(fitted.yaw, predicted[tid].yaw))
                registered = register(shape[1], shape[0], start, index, held + others, config=config.register)
        done.add(tid)
        if registered is not None:
            track.update(registered.box)
            box = registered.box
            if world and ann.label in config.motion_heading and not ann.verified:
                box = Box3D(box.center, box.size, _heading_from_motion(track, history, box.yaw, config))
            held.append(Box3D(box.center, tuple(s + 0.2 for s in box.size), box.yaw))
            result.refound += 1
            result.registered += 1
            _add(result, len(matched.boxes), set(tracks), tid, ann, box, False, config)
            continue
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
        _add(result, len(matched.boxes), set(tracks), tid, ann, box, is_predicted, config)
    return result


def registers(box: Box3D, config: TrackingConfig) -> bool:
    """Whether a track whose box is ``box`` is followed by registering its points: a rigid object's.
    A walker is none (its legs swing, and it moves less than its size a frame): it is re-fitted."""
    return max(box.size[:2]) >= config.small_object


def _follow_verified(result: PropagationResult, verified: dict[int, BoxAnnotation],
                     predicted: dict[int, Box3D]) -> None:
    """The frame's machine-made, unverified boxes of tracks carried from a verified box take that
    box's direction and size (tracked before the annotator turned or resized it there: they would
    bring the old heading back in the next frames).  Their place stays."""
    for k, b in enumerate(result.boxes):
        ann = verified.get(b.track_id)
        if ann is None or b.track_id not in predicted or b.verified or b.source not in ("tracked", "interpolated"):
            continue
        yaw = b.box.yaw
        if abs(wrap_angle(yaw - predicted[b.track_id].yaw)) > math.pi / 2:
            yaw = wrap_angle(yaw + math.pi)
        if yaw == b.box.yaw and b.box.size == ann.box.size:
            continue
        result.boxes[k] = replace(b, box=Box3D(b.box.center, ann.box.size, yaw))
        result.notes.append(f"box {b.id} of track {b.track_id} takes the direction and size of its verified box")


def _add(result: PropagationResult, existing: int, carried: set[int], tid: int, ann: BoxAnnotation, box: Box3D,
         predicted: bool, config: TrackingConfig) -> None:
    """Add track ``tid``'s box to ``result``, or, where one of the frame's own boxes (its first
    ``existing``, of no track carried here) lies on it, merge the two: never two boxes of one object.
    A verified box there is the annotator's and stays as it is (the track stops there); an unverified
    one takes the track's id, and the track's box where that was verified (the annotator's size and
    place, moved here), else it keeps its own (fitted on these very points)."""
    best, k = max(((bev_iou(result.boxes[k].box, box), k) for k in range(existing)
                   if result.boxes[k].track_id not in carried), default=(0.0, -1))
    if best < config.duplicate_iou:
        result.boxes.append(_tracked(tid, ann, box, predicted))
        return
    mine = result.boxes[k]
    result.merged += 1
    if mine.verified:
        result.notes.append(f"track {tid} met verified box {mine.id} in this frame: that box is kept as it is")
        return
    if ann.verified and not predicted:
        result.boxes[k] = replace(mine, box=box, track_id=tid, label=ann.label, source="tracked",
                                  attributes={"predicted": False})
    else:
        result.boxes[k] = replace(mine, track_id=tid)
    result.notes.append(f"box {mine.id} is track {tid}'s object: it takes the track's id"
                        f"{' and box' if ann.verified and not predicted else ''}, no second box")


def _tracked(tid: int, ann: BoxAnnotation, box: Box3D, predicted: bool) -> BoxAnnotation:
    """Track ``tid``'s box in the target frame: machine-made, unverified, of the track's class."""
    return BoxAnnotation(id=f"t{tid}-{uuid.uuid4().hex[:8]}", box=box, label=ann.label, track_id=tid,
                         source="tracked", verified=False, attributes={"predicted": predicted})
