"""Camera fusion routes: instance masks on the points, the masked image, a box's class and crop.

The masks come from the recording's precomputed COCO files (``instances/<frame>.json``);
without them the routes answer 503 saying so.
"""

from __future__ import annotations

import base64
import io

import numpy as np
from flask import Blueprint, Response, jsonify, url_for
from PIL import Image

from app.api.requests import json_object, require
from app.errors import ApiError
from app.state import get_state
from latte.annotation import BoxAnnotation
from latte.calibration import CalibrationError
from latte.dataset import load_calibration
from latte.fusion.labels import vote_label
from latte.fusion.projection import instances_of_projected, project_points
from latte.fusion.render import crop, masked_image
from latte.labels.classes import keyword_label
from latte.segmentation.precomputed import InstancesFileError, instances_path, load_instances

bp = Blueprint("fusion", __name__, url_prefix="/api/frames/<seq>/<frame>")


def _image(ref) -> np.ndarray:
    if ref.image is None or not ref.image.is_file():
        raise ApiError(404, "not_found", f"frame {ref.sequence_id}/{ref.frame_id} has no camera image")
    with Image.open(ref.image) as image:
        return np.asarray(image.convert("RGB"))


def clicked_instance_label(seq: str, frame: str, point) -> str | None:
    """The class the camera gives the point nearest a click, or None (no masks, no instance, no keyword)."""
    try:
        loaded, (_, _, instances, ids, _) = _fusion(seq, frame)
    except (ApiError, CalibrationError):
        return None  # no camera help for this frame: one-click still works
    _, nearest = loaded.index.all_tree.query(np.asarray(point))  # the one-click builds this index anyway
    return keyword_label(instances[ids[nearest]].class_name) if ids[nearest] >= 0 else None


def _fusion(seq: str, frame: str):
    """The frame's image, calibration, instances and per-point instance ids (cached with the frame)."""
    state = get_state()
    ref = state.dataset.frame(seq, frame)
    loaded = state.frames.get(ref)
    if loaded.fusion is None:
        path = instances_path(state.dataset.sequence(seq).root, ref.frame_id)
        if not path.is_file():
            raise ApiError(503, "no_segmentation",
                           f"no instance masks for this frame ({path} is missing), and running Mask R-CNN "
                           "is not set up on this server yet")
        image = _image(ref)
        calib = load_calibration(ref)
        size = (image.shape[1], image.shape[0])
        try:
            instances = load_instances(path, size)
        except InstancesFileError as exc:
            raise ApiError(422, "unreadable_frame", str(exc)) from None
        projection = project_points(loaded.points, calib, size)
        ids = instances_of_projected(projection, instances, ground=loaded.ground)
        loaded.fusion = (image, calib, instances, ids, projection[3])
    return loaded, loaded.fusion


@bp.post("/segmentation")
def segmentation(seq: str, frame: str):
    """``{instances, point_instances, masked_image_url}`` from the frame's instance masks."""
    loaded, (_, _, instances, ids, _) = _fusion(seq, frame)
    return jsonify({
        "source": "masks",
        "instances": [{"class_name": i.class_name, "score": i.score, "label": keyword_label(i.class_name),
                       "box": list(i.box)} for i in instances],
        "point_instances": ids.tolist(),
        "masked_image_url": url_for("fusion.segmentation_image", seq=seq, frame=frame),
    })


@bp.get("/segmentation.png")
def segmentation_image(seq: str, frame: str):
    _, (image, _, instances, _, _) = _fusion(seq, frame)
    buffer = io.BytesIO()
    Image.fromarray(masked_image(image, instances)).save(buffer, format="PNG")
    return Response(buffer.getvalue(), mimetype="image/png")


@bp.post("/label")
def label(seq: str, frame: str):
    """``{box}`` -> ``{label, score, source, in_fov, crop_url}``; label null when nothing matched."""
    data = json_object()
    box = BoxAnnotation.from_json(require(data, "box")).box
    loaded, (image, calib, instances, ids, in_view) = _fusion(seq, frame)
    vote = vote_label(box, loaded.points, in_view, ids, instances)
    cut = crop(image, box, calib)
    crop_url = None
    if cut is not None and cut.size:
        buffer = io.BytesIO()
        Image.fromarray(cut).save(buffer, format="JPEG", quality=90)
        crop_url = "data:image/jpeg;base64," + base64.b64encode(buffer.getvalue()).decode()
    return jsonify({"label": vote.label, "score": vote.score, "source": "masks" if vote.label else None,
                    "in_fov": vote.in_fov and cut is not None, "votes": vote.votes, "crop_url": crop_url})
