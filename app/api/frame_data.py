"""Per-frame data: points and ground as binary buffers, the camera image, one-click boxes."""

from __future__ import annotations

import uuid

from flask import Blueprint, Response, jsonify, send_file

from app.api.fusion import clicked_instance_label
from app.api.requests import json_object, require
from app.errors import ApiError
from app.state import get_state
from latte.annotation import BoxAnnotation, ValidationError, parse_point
from latte.dataset import load_calibration
from latte.labels.classes import CLASSES
from latte.oneclick import one_click
from latte.tracking.sequence import propagate_frames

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
    loaded = state.frames.get(state.dataset.frame(seq, frame))
    return _binary(loaded.points_bytes, len(loaded.points))


@bp.get("/ground")
def ground(seq: str, frame: str):
    """uint8, N: 1 where the point is ground."""
    state = get_state()
    loaded = state.frames.get(state.dataset.frame(seq, frame))
    return _binary(loaded.ground_bytes, len(loaded.ground))


@bp.get("/image")
def image(seq: str, frame: str):
    ref = get_state().dataset.frame(seq, frame)
    if ref.image is None:
        raise ApiError(404, "not_found", f"frame {seq}/{frame} has no camera image")
    if not ref.image.is_file():
        raise ApiError(422, "unreadable_frame", f"camera image {ref.image} is missing")
    return send_file(ref.image, mimetype=IMAGE_TYPES.get(ref.image.suffix.lower(), "application/octet-stream"))


@bp.get("/calibration")
def calibration(seq: str, frame: str):
    """The frame's ``P2`` (3x4), ``R0_rect`` (3x3), ``T_cam_velo`` (4x4) and image size, for drawing boxes."""
    ref = get_state().dataset.frame(seq, frame)
    calib = load_calibration(ref)
    return jsonify({
        "P2": calib.P2.tolist(),
        "R0_rect": calib.R0_rect.tolist(),
        "T_cam_velo": calib.T_cam_velo.tolist(),
        "T_rect_velo": calib.T_rect_velo.tolist(),
        "image_size": list(calib.image_size) if calib.image_size else None,
    })


@bp.post("/oneclick")
def oneclick(seq: str, frame: str):
    """``{point: [x, y, z], label?}`` -> ``{box, point_indices, shape_class, label}``; 422 when no object is there.

    Without a label, the camera's instance under the clicked point proposes one (source "fusion").
    """
    state = get_state()
    ref = state.dataset.frame(seq, frame)
    data = json_object()
    point = parse_point(require(data, "point"))
    label = data.get("label")
    if label is not None and label not in CLASSES:
        raise ValidationError(f"label {label!r:.40} is not one of {list(CLASSES)} or null")
    source = "oneclick"
    if label is None:
        # A click on a point inside a camera mask proposes that instance's class, and sizes by it.
        label = clicked_instance_label(seq, frame, point)
        source = "fusion" if label else source
    result = one_click(state.frames.get(ref).index, point, label=label)
    box = BoxAnnotation(id=uuid.uuid4().hex[:12], box=result.box, label=label, source=source)
    return jsonify({
        "box": box.to_json(),
        "point_indices": result.point_indices.tolist(),
        "shape_class": result.shape_class,
        "label": label,
    })


@bp.post("/propagate")
def propagate(seq: str, frame: str):
    """``{to_frame}`` -> ``{boxes, refound, predicted, associated, notes}``: this frame's tracks carried there.

    ``boxes`` is the whole of ``to_frame``: its saved boxes (with track ids where they
    continue a track) and the tracked ones, unsaved, for the annotator to check.
    """
    state = get_state()
    ref = state.dataset.frame(seq, frame)
    to_frame = require(json_object(), "to_frame")
    if not isinstance(to_frame, str):
        raise ValidationError(f"to_frame must be a frame id string, got {to_frame!r:.40}")
    target = state.dataset.frame(seq, to_frame)
    if target.frame_id == ref.frame_id:
        raise ValidationError("to_frame must differ from the frame propagated from")
    result = propagate_frames(state.dataset, state.store, lambda r: state.frames.get(r).index,
                              seq, ref.frame_id, target.frame_id)
    return jsonify({
        "boxes": [b.to_json() for b in result.boxes],
        "refound": result.refound,
        "predicted": result.predicted,
        "associated": result.associated,
        "notes": result.notes,
    })
