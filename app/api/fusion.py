"""Camera fusion routes: instance masks on the points, the masked image, a box's class and crop.

Masks come from the frame's precomputed COCO file (``instances/<frame>.json``) or from
Mask R-CNN run on its image (``source``: ``auto`` takes the file when there is one,
``masks`` or ``maskrcnn`` one source only).  Where neither can be had the routes answer
503 saying how to provide weights; the rest of the tool keeps working.  The policy
lives in :mod:`latte.fusion.camera`; these views parse and serialise.
"""

from __future__ import annotations

import base64
import io

import numpy as np
from flask import Blueprint, Response, jsonify, request, url_for
from PIL import Image

from app.api.requests import camera_of, int32_base64, json_object, require
from app.errors import ApiError
from app.state import get_state
from latte.annotation import BoxAnnotation
from latte.calibration import CalibrationError
from latte.dataset import load_calibration
from latte.exchange.common import image_size
from latte.fusion.camera import CameraLabelUnavailable, ClickedInstance, NoImageError, camera_label, clicked_instance
from latte.fusion.render import masked_image
from latte.labels.classes import keyword_label
from latte.labels.kitti import project_box_2d
from latte.segmentation.sources import MASK_SOURCES, SegmentationUnavailable

bp = Blueprint("fusion", __name__, url_prefix="/api/frames/<seq>/<frame>")


def _source(value) -> str:
    value = "auto" if value is None else value
    if value not in MASK_SOURCES:
        raise ApiError(400, "bad_request", f"source must be one of {list(MASK_SOURCES)}, got {value!r:.40}")
    return value


def _fusion(seq: str, frame: str, source: str = "auto", run_model: bool = True, camera: str | None = None) -> tuple:
    """The served frame and its fusion (``latte.fusion.frame_fusion.FrameFusion``) through ``camera`` (the
    first without); raises SegmentationUnavailable."""
    state = get_state()
    ref = state.dataset.frame(seq, frame)
    served = state.frames.get(ref)
    ref = camera_of(ref, camera)
    try:
        fusion = served.fusion.get(served.frame, ref, state.dataset.sequence(seq).root, source, state.segmenter,
                                   state.cache_dir / "segmentation" / ref.sequence_id, run_model)  # the index's id
    except NoImageError as exc:
        raise ApiError(404, "not_found", str(exc)) from None
    return served, fusion


def _unavailable(exc: Exception) -> ApiError:
    return ApiError(503, "no_segmentation", str(exc))


def frame_fusion_or_none(seq: str, frame: str, run_model: bool = True):
    """The frame's fusion ("auto": masks file, else Mask R-CNN unless ``run_model`` is false), or None
    where none can be had."""
    try:
        return _fusion(seq, frame, run_model=run_model)[1]
    except (SegmentationUnavailable, ApiError, CalibrationError):
        return None


def clicked_instance_of(seq: str, frame: str, point) -> ClickedInstance | None:
    """The camera instance under a click (its class and the points it keeps), or None (no masks,
    no instance there)."""
    try:
        served, fusion = _fusion(seq, frame, run_model=False)
    except (SegmentationUnavailable, ApiError, CalibrationError):
        return None  # no camera help for this frame: one-click still works
    return clicked_instance(served.frame, fusion, point)


@bp.post("/segmentation")
def segmentation(seq: str, frame: str):
    """``{source?, camera?}`` -> ``{source, instances, point_instances, masked_image_url}``; ``point_instances``:
    each point's instance index (-1 none), base64 of little-endian int32 (N).  ``camera``: one of the
    frame's cameras (the first without; masks files are the first camera's, the others have Mask R-CNN)."""
    data = json_object() if request.get_data(cache=True) else {}
    source = _source(data.get("source"))
    camera = data.get("camera")
    try:
        _, fusion = _fusion(seq, frame, source, camera=camera)
    except SegmentationUnavailable as exc:
        raise _unavailable(exc) from None
    return jsonify({
        "source": fusion.source,
        "instances": [{"class_name": i.class_name, "score": i.score, "label": keyword_label(i.class_name),
                       "box": list(i.box)} for i in fusion.instances],
        "point_instances": int32_base64(fusion.ids),
        "masked_image_url": url_for("fusion.segmentation_image", seq=seq, frame=frame, source=source,
                                    **({"camera": camera} if camera else {})),
    })


@bp.get("/segmentation.png")
def segmentation_image(seq: str, frame: str):
    try:
        _, fusion = _fusion(seq, frame, _source(request.args.get("source")), camera=request.args.get("camera"))
    except SegmentationUnavailable as exc:
        raise _unavailable(exc) from None
    buffer = io.BytesIO()
    Image.fromarray(masked_image(fusion.image, fusion.instances)).save(buffer, format="PNG")
    return Response(buffer.getvalue(), mimetype="image/png")


def _jpeg_data_url(pixels: np.ndarray) -> str:
    buffer = io.BytesIO()
    Image.fromarray(pixels).save(buffer, format="JPEG", quality=90)
    return "data:image/jpeg;base64," + base64.b64encode(buffer.getvalue()).decode()


@bp.post("/label")
def label(seq: str, frame: str):
    """``{box, source?, camera?}`` -> ``{label, score, source, in_fov, crop_url, ...}``; label null when nothing
    matched; ``camera`` as for /segmentation.

    The masks vote first (``source`` "masks" or "maskrcnn"); when they give no label the
    crop classifier answers (``source`` "classifier", with its top classes).  503 only
    when neither source can be had.
    """
    state = get_state()
    data = json_object()
    box = BoxAnnotation.from_json(require(data, "box")).box
    source = _source(data.get("source"))
    camera = data.get("camera")
    ref = camera_of(state.dataset.frame(seq, frame), camera)
    why = None
    try:
        served, fusion = _fusion(seq, frame, source, camera=camera)
    except SegmentationUnavailable as exc:
        served, fusion, why = state.frames.get(state.dataset.frame(seq, frame)), None, str(exc)
    try:
        said = camera_label(served.frame, ref, box, fusion, state.classifier, why)
    except CameraLabelUnavailable as exc:
        raise ApiError(503, "no_segmentation", str(exc)) from None
    except NoImageError as exc:
        raise ApiError(404, "not_found", str(exc)) from None
    answer = {"label": said.label, "score": said.score, "source": said.source, "in_fov": said.in_fov,
              "votes": said.votes, "crop_url": _jpeg_data_url(said.crop) if said.crop is not None else None}
    if said.label is not None and said.source != "classifier":
        answer["behind"] = said.behind
    if said.top is not None:
        answer["classifier_top"] = [{"class_name": n, "score": p} for n, p in said.top]
    if said.source == "classifier":
        answer["class_name"] = said.class_name
    if said.unavailable:
        answer["unavailable"] = said.unavailable
    return jsonify(answer)


@bp.post("/visibility")
def visibility(seq: str, frame: str):
    """``{box}`` -> ``{occluded, occluded_share, rays, truncated}``: what the export writes for the box where
    the annotator set nothing: its occlusion level from the scan's rays (0-3, KITTI's; the hidden share of
    the ``rays`` measured, null where unknown) and its truncation by the first camera (0-1; null where
    the frame has no calibration or the box is out of the camera's view)."""
    state = get_state()
    box = BoxAnnotation.from_json(require(json_object(), "box")).box
    ref = state.dataset.frame(seq, frame)
    served = state.frames.get(ref)
    seen = served.rays.occlusion(box)
    truncated = None
    try:
        calib = load_calibration(ref)
        projected = project_box_2d(box, calib, image_size(ref, calib))
        truncated = None if projected is None else round(float(projected[1]), 4)
    except CalibrationError:
        pass
    return jsonify({"occluded": seen.level, "occluded_share": None if seen.share is None else round(seen.share, 4),
                    "rays": seen.measured, "truncated": truncated})
