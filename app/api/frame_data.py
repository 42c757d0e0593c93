"""Per-frame data: points and ground as binary buffers, the camera image, one-click boxes."""

from __future__ import annotations

import uuid

from flask import Blueprint, Response, jsonify, request, send_file

from app.api.fusion import clicked_instance_of, frame_fusion_or_none
from app.api.requests import camera_of, int32_base64, json_object, request_user, require
from app.errors import ApiError
from app.proposing import frame_proposals
from app.state import get_state
from latte.annotation import (
    BoxAnnotation,
    ValidationError,
    find_duplicate,
    parse_boxes,
    parse_point,
    parse_track_id,
)
from latte.calibration import NEAR_PLANE, CalibrationError
from latte.dataset import load_calibration
from latte.deleted import at_deleted
from latte.exchange import reference_boxes
from latte.fusion.camera import click_box_label
from latte.labels.classes import CLASSES
from latte.oneclick import NoObjectError, one_click
from latte.placement import place_box, refused_click_offer
from latte.provenance import DUPLICATE_IOU, PROPOSAL_OVERLAP, known_vehicles
from latte.tracking.sequence import (
    NothingToTrack,
    check_something_to_track,
    deleted_at,
    propagate_frames,
    track_through,
)

bp = Blueprint("frame_data", __name__, url_prefix="/api/frames/<seq>/<frame>")
IMAGE_TYPES = {".png": "image/png", ".jpg": "image/jpeg", ".jpeg": "image/jpeg"}


def _binary(payload: bytes, count: int) -> Response:
    response = Response(payload, mimetype="application/octet-stream")
    response.headers["X-Point-Count"] = str(count)
    response.headers["Cache-Control"] = "no-cache"
    return response


@bp.get("/points")
def points(seq: str, frame: str):
    """Little-endian float32, N x 4 ``[x, y, z, reflectance]``, LiDAR frame."""
    state = get_state()
    served = state.frames.get(state.dataset.frame(seq, frame))
    state.frames.warm_later(served)  # the page shows it, or will next: its index and proposals made ready
    return _binary(served.points_bytes, len(served.frame.points))


@bp.get("/ground")
def ground(seq: str, frame: str):
    """uint8, N: 1 where the point is ground."""
    state = get_state()
    served = state.frames.get(state.dataset.frame(seq, frame))
    return _binary(served.ground_bytes, len(served.frame.ground))


@bp.get("/image")
def image(seq: str, frame: str):
    """The frame's camera image; ``?camera=NAME`` one of its cameras (the first without)."""
    ref = camera_of(get_state().dataset.frame(seq, frame), request.args.get("camera"))
    if ref.image is None:
        raise ApiError(404, "not_found", f"frame {seq}/{frame} has no camera image")
    if not ref.image.is_file():
        raise ApiError(422, "unreadable_frame", f"camera image {ref.image} is missing")
    return send_file(ref.image, mimetype=IMAGE_TYPES.get(ref.image.suffix.lower(), "application/octet-stream"))


def _calibration_json(calib) -> dict:
    return {
        "P2": calib.P2.tolist(),
        "R0_rect": calib.R0_rect.tolist(),
        "T_cam_velo": calib.T_cam_velo.tolist(),
        "T_rect_velo": calib.T_rect_velo.tolist(),
        "image_size": list(calib.image_size) if calib.image_size else None,
        "near": NEAR_PLANE,  # the one near-plane rule: points nearer the camera get no pixel
    }


@bp.get("/calibration")
def calibration(seq: str, frame: str):
    """The first camera's ``P2`` (3x4), ``R0_rect`` (3x3), ``T_cam_velo`` (4x4) and image size, for
    drawing boxes, and ``cameras``: each of the frame's cameras, ``{name, calibration}`` (calibration
    null, with ``error``, where that camera's cannot be read)."""
    ref = get_state().dataset.frame(seq, frame)
    answer = _calibration_json(load_calibration(ref))
    answer["cameras"] = []
    for name in ref.camera_names:
        try:
            calib = load_calibration(ref.camera(name))
            answer["cameras"].append({"name": name, "calibration": _calibration_json(calib)})
        except CalibrationError as exc:
            answer["cameras"].append({"name": name, "calibration": None, "error": str(exc)})
    return jsonify(answer)




@bp.post("/oneclick")
def oneclick(seq: str, frame: str):
    """``{point: [x, y, z], label?, boxes?, indices?}`` -> ``{box, point_count, shape_class, label, duplicate_of}``
    (and ``point_indices``, base64 int32, where ``indices`` is true: the page only counts them).

    Without a label the camera's instance under the clicked point proposes one (source
    "fusion"); without one either, the size class the box was fitted with is proposed
    (``attributes.proposal`` "size", unverified).  ``boxes``: the frame's boxes as the page
    has them; a new box overlapping one of them (BEV IoU > 0.5) answers ``duplicate_of``
    its id and no box, and their vehicles tell a sparse cluster the way the traffic runs
    (:func:`latte.provenance.known_vehicles`).  A new box has no track id yet: in a sequence it gets one
    when it is first saved (no id is spent on boxes nobody keeps).  422
    when no object is there, with ``place``: a box of a plausible class standing on the
    ground at the click, for the page to offer.
    """
    state = get_state()
    ref = state.dataset.frame(seq, frame)
    data = json_object()
    point = parse_point(require(data, "point"))
    label = data.get("label")
    if label is not None and label not in CLASSES:
        raise ValidationError(f"label {label!r:.40} is not one of {list(CLASSES)} or null")
    existing = parse_boxes(data.get("boxes", []))
    # A click on a point inside a camera mask keeps that instance's points only (a car merged
    # with its neighbour or a wall is split where the camera tells them apart), proposes the
    # instance's class and sizes by it.
    instance = clicked_instance_of(seq, frame, point)
    camera = instance.label if instance is not None and label is None else None
    index = state.index_of(ref)
    try:
        result = one_click(index, point, label=label, hint=camera,
                           keep=instance.keep if instance is not None else None,
                           neighbours=known_vehicles(existing, point))
    except NoObjectError as exc:
        guess, placed = refused_click_offer(index, point[:2], label or camera, exc.oversized)
        box = _new_box(seq, placed, guess, "manual")
        # Why that class: asked for, seen by the camera, or a guess; "oversized": the refusal said wall or
        # building, and a truck against a wall is what such a cluster hides when it is an object at all.
        why = "asked" if label else "camera" if camera else "oversized" if exc.oversized else "guess"
        raise ApiError(422, "no_object", str(exc), place=box.to_json(), place_reason=why) from None
    label, source, attributes = click_box_label(label, camera, result.shape_class)
    duplicate = find_duplicate(existing, result.box, DUPLICATE_IOU)
    box = None if duplicate else _new_box(seq, result.box, label, source, attributes)
    answer = {
        "box": box.to_json() if box else None,
        "point_count": int(len(result.point_indices)),
        "shape_class": result.shape_class,
        "label": label,
        "duplicate_of": duplicate.id if duplicate else None,
    }
    indices = data.get("indices", False)
    if not isinstance(indices, bool):
        raise ValidationError(f"indices must be true or false, got {indices!r:.20}")
    if indices:
        answer["point_indices"] = int32_base64(result.point_indices)
    return jsonify(answer)


def _new_box(seq: str, box, label: str | None, source: str, attributes: dict | None = None) -> BoxAnnotation:
    """A box made now, unsaved: a fresh id, and no track id yet (in a sequence it gets its track when
    it is first saved: ids are not spent on boxes nobody keeps)."""
    return BoxAnnotation(id=uuid.uuid4().hex[:12], box=box, label=label, track_id=None, source=source,
                         attributes=attributes or {})


def _numbers(value, n: int, name: str) -> list[float]:
    """A JSON list of ``n`` finite numbers, or a 400 naming ``name``."""
    if not isinstance(value, list) or len(value) != n:
        raise ValidationError(f"{name} must be a list of {n} numbers, got {value!r:.60}")
    return list(parse_point([*value, 0.0, 0.0][:3], name))[:n]


@bp.post("/place")
def place(seq: str, frame: str):
    """``{center: [x, y], label, size?: [l, w], yaw?}`` -> ``{box}``: a box drawn by hand, unsaved.

    It stands on the road under it (the frame's ground points around it) with the height of
    ``label``'s size prior; without ``size`` the prior's footprint.  Source "manual".
    """
    state = get_state()
    ref = state.dataset.frame(seq, frame)
    data = json_object()
    center = _numbers(require(data, "center"), 2, "center")
    label = require(data, "label")
    index = state.index_of(ref)
    priors = index.config.size_priors
    if label not in priors:
        raise ValidationError(f"label {label!r:.40} is not one of {list(priors)}")
    size = _numbers(data["size"], 2, "size") if data.get("size") is not None else None
    [yaw] = _numbers([data.get("yaw", 0.0)], 1, "yaw")
    try:
        placed = place_box(index, center, label, size, yaw, priors)
    except ValueError as exc:
        raise ValidationError(str(exc)) from None
    return jsonify({"box": _new_box(seq, placed, label, "manual").to_json()})


@bp.get("/reference")
def reference(seq: str, frame: str):
    """``{boxes}``: the recording's own labels of this frame (KITTI ``label_2``), read-only, in the
    LiDAR frame; empty when it has none."""
    ref = get_state().dataset.frame(seq, frame)
    return jsonify({"boxes": [b.to_json() for b in reference_boxes(ref)]})




@bp.post("/propose")
@bp.post("/autolabel")  # the route's first name, kept for clients written against it
def propose_all(seq: str, frame: str):
    """``{boxes?}`` -> ``{boxes, camera, deleted_places}``: a proposed box for every object of the frame, not saved.

    Each has a ``label``, source "auto", unverified, and ``attributes.score`` in [0, 1] (how sure
    the tool is that this is that class of object) and ``attributes.proposal`` ("masks": a camera
    instance, "shape": a group of points shaped like the class).  ``boxes``: the frame's boxes as
    the page has them; proposals overlapping one of them are left out, and so are those where the
    annotator deleted a box (in this frame, or through the poses in another frame of the recording:
    :mod:`latte.deleted`), counted in ``deleted_places``.  ``camera``: whether masks took part.
    """
    state = get_state()
    ref = state.dataset.frame(seq, frame)
    existing = parse_boxes(json_object().get("boxes", []) if request.get_data(cache=True) else [])
    fusion = frame_fusion_or_none(seq, frame)
    sequence = state.dataset.sequence(seq)
    deleted = deleted_at(state.store, sequence, ref.frame_id, _poses_or_start(sequence) if sequence.is_sequence
                         else None)
    boxes, offered, refused = [], [], 0
    for p, features, learned in frame_proposals(state, seq, ref, fusion):
        if at_deleted(p.box, deleted) is not None:
            refused += 1
        elif find_duplicate(existing, p.box, PROPOSAL_OVERLAP) is None:
            attributes = {"score": round(p.score, 3), "proposal": p.source}
            if p.rule_score is not None:  # blended with what labelled real frames taught: the rules' own
                attributes["rules"] = round(p.rule_score, 3)
            if learned:  # the score is partly what the project learned: the rules' own beside it
                attributes.update(learned=round(learned, 2), rule_score=round(float(features[0]), 3))
            boxes.append(_new_box(seq, p.box, p.label, "auto", attributes))
            offered.append((boxes[-1], features))
    state.proposal_learner.remember(seq, ref.frame_id, offered)  # the next save says which were kept
    return jsonify({"boxes": [b.to_json() for b in boxes], "camera": fusion is not None, "deleted_places": refused})


def make_ready(served) -> None:
    """What a frame the page shows (or will show next) needs at once, made in the background: its
    one-click index and its proposals with the camera masks it has (Mask R-CNN is not run for it): the
    proposals are made on the index, which the frame keeps."""
    seq, frame = served.ref.sequence_id, served.ref.frame_id
    frame_proposals(get_state(), seq, served.ref, frame_fusion_or_none(seq, frame, run_model=False))


def _tracked_recording(sequence) -> None:
    """A 422 for a set of unrelated frames: nothing is tracked between them."""
    if not sequence.is_sequence:
        raise ApiError(422, "not_a_sequence",
                       f"{sequence.id} is a set of unrelated frames: nothing is tracked from one into another")


def _poses_or_start(sequence, state=None):
    """The sequence's poses where they are known; else None, with the odometry started in the
    background for the next request (this one goes without; the poses route says why it failed)."""
    state = state or get_state()
    poses = state.poses.ready(sequence)
    if poses is None:
        try:
            state.poses.get(sequence)
        except RuntimeError:
            pass
    return poses


MAX_PROPAGATE_BOXES = 500  # boxes one propagate request carries (2,000 took 11.4 s here)


@bp.post("/propagate")
def propagate(seq: str, frame: str):
    """``{to_frame, propose_new?}`` -> ``{boxes, refound, predicted, hidden, new, associated, notes,
    source_track_ids}``: this frame's tracks carried there.  Writes no annotation;
    ``source_track_ids`` names the track ids given to this frame's boxes that had none.

    ``boxes`` is the whole of ``to_frame``: its saved boxes (with track ids where they
    continue a track) and the tracked ones, unsaved, for the annotator to check.  ``hidden``:
    the tracks with no points where they are predicted (no box; looked for again next frame).
    ``propose_new``: also propose the objects that entered ``to_frame`` (whole-frame proposals
    no box there covers, ``attributes.new``; the camera takes part where the frame has masks
    already, the model is not run for this); ``new`` counts them.
    """
    state = get_state()
    ref = state.dataset.frame(seq, frame)
    data = json_object()
    to_frame = require(data, "to_frame")
    if not isinstance(to_frame, str):
        raise ValidationError(f"to_frame must be a frame id string, got {to_frame!r:.40}")
    propose_new = data.get("propose_new", False)
    if not isinstance(propose_new, bool):
        raise ValidationError(f"propose_new must be true or false, got {propose_new!r:.20}")
    target = state.dataset.frame(seq, to_frame)
    if target.frame_id == ref.frame_id:
        raise ValidationError("to_frame must differ from the frame propagated from")
    sequence = state.dataset.sequence(seq)
    _tracked_recording(sequence)
    carried = len(state.store.load(seq, ref.frame_id).boxes)
    if carried > MAX_PROPAGATE_BOXES:  # about 6 ms a box: a request holds a thread for seconds at most
        raise ApiError(422, "too_many_boxes", f"{seq}/{ref.frame_id} has {carried} boxes; one request carries "
                       f"at most {MAX_PROPAGATE_BOXES} into the next frame: track_through runs more as a job")
    poses = _poses_or_start(sequence)

    features = {}  # box -> its features: the objects that entered are remembered as offered

    def proposals(r):
        found = frame_proposals(state, seq, r, frame_fusion_or_none(seq, r.frame_id, run_model=False))
        features.update((p.box, f) for p, f, _ in found)
        return [p for p, _, _ in found]

    settings = state.settings_of(seq)
    result = propagate_frames(state.dataset, state.store, state.index_of,
                              seq, ref.frame_id, target.frame_id, config=settings.tracking, poses=poses,
                              propose=proposals if propose_new else None)
    state.proposal_learner.remember(seq, target.frame_id, [(b, features[b.box]) for b in result.boxes
                                                           if b.attributes.get("new") and b.box in features])
    return jsonify({
        "boxes": [b.to_json() for b in result.boxes],
        "refound": result.refound,
        "predicted": result.predicted,
        "hidden": sorted(result.hidden),
        "new": sum(1 for b in result.boxes if b.attributes.get("new")),
        "associated": result.associated,
        "merged": result.merged,
        "notes": result.notes,
        "source_track_ids": result.source_track_ids,
    })


MAX_TRACK_THROUGH = 50  # frames one job carries tracks through (about 0.3 s a frame here)


@bp.post("/track_through")
def track_through_route(seq: str, frame: str):
    """``{frames: K, backward?: bool, track_ids?: [N]}`` -> 202 ``{job}``: this frame's tracks (all, or
    those named) carried through the next (previous) K frames as a background job (:mod:`app.jobs`),
    each frame saved as a new revision as it is reached, merged into what was saved there meanwhile;
    a lost track keeps its predicted box there and stops.  The job's result: ``{frames, unchanged,
    lost: {track_id: frame}, notes}``.  422 when the frame has no track to carry (nothing starts)."""
    from app.api.jobs import start

    state = get_state()
    ref = state.dataset.frame(seq, frame)
    sequence = state.dataset.sequence(seq)
    _tracked_recording(sequence)
    data = json_object()
    count = require(data, "frames")
    if not isinstance(count, int) or isinstance(count, bool) or not 1 <= count <= MAX_TRACK_THROUGH:
        raise ValidationError(f"frames must be an integer from 1 to {MAX_TRACK_THROUGH}, got {count!r:.20}")
    backward = data.get("backward", False)
    if not isinstance(backward, bool):
        raise ValidationError(f"backward must be true or false, got {backward!r:.20}")
    ids = data.get("track_ids")
    if ids is not None:
        if not isinstance(ids, list) or not 1 <= len(ids) <= 1000:
            raise ValidationError("track_ids must be a list of 1 to 1000 track ids")
        ids = [parse_track_id(i, "track_ids[]") for i in ids]
        if None in ids:
            raise ValidationError("track_ids must hold track ids, not null")
    try:
        check_something_to_track(state.store, seq, ref.frame_id, set(ids) if ids is not None else None)
    except NothingToTrack as exc:
        raise ApiError(422, "nothing_to_track", str(exc)) from None
    user = request_user()

    def work(progress, cancelled):
        poses = _poses_or_start(sequence, state)
        result = track_through(state.dataset, state.store, state.index_of, seq, ref.frame_id, count,
                               -1 if backward else 1, set(ids) if ids is not None else None, poses,
                               progress=progress, user=user, cancelled=cancelled,
                               config=state.settings_of(seq).tracking)
        notes = list(result.notes)
        if poses is None:
            failed = state.poses.failure(sequence)
            notes.append(f"{failed}: this run did not follow the ego motion" if failed else
                         "the sensor's poses are still being computed: this run did not follow the ego motion")
        elif poses.gaps:
            notes.append(f"{len(poses.gaps)} frame(s) have no pose (their scans could not be read): "
                         f"{', '.join(sorted(poses.gaps)[:5])}")
        return {"frames": result.frames, "unchanged": result.unchanged,
                "lost": {str(k): v for k, v in result.lost.items()}, "notes": notes}

    direction = "previous" if backward else "next"
    return start("track_through", f"tracking {seq}/{ref.frame_id} through the {direction} {count} frames",
                 count, work)
