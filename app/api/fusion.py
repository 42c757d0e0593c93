"""Camera fusion routes: instance masks on the points, the masked image, a box's class and crop.

Masks come from the frame's precomputed COCO file (``instances/<frame>.json``) or from
Mask R-CNN run on its image (``source``: ``auto`` takes the file when there is one,
``masks`` or ``model`` one source only).  Where neither can be had the routes answer
503 saying how to provide weights; the rest of the tool keeps working.
"""

from __future__ import annotations

import base64
import io

import numpy as np
from flask import Blueprint, Response, jsonify, request, url_for
from PIL import Image

from app.api.requests import json_object, require
from app.errors import ApiError
from app.state import get_state
from latte.annotation import BoxAnnotation
from latte.calibration import CalibrationError
from latte.dataset import load_calibration, load_image
from latte.fusion.frame import FrameFusion
from latte.fusion.render import crop, masked_image
from latte.labels.classes import keyword_label
from latte.segmentation.sources import SOURCES, SegmentationUnavailable, resolved_source, segment_frame
from latte.segmentation.weights import CheckpointError, WeightsUnavailable

bp = Blueprint("fusion", __name__, url_prefix="/api/frames/<seq>/<frame>")


def _image(ref) -> np.ndarray:
    if ref.image is None or not ref.image.is_file():
        raise ApiError(404, "not_found", f"frame {ref.sequence_id}/{ref.frame_id} has no camera image")
    return load_image(ref.image)


def _source(value) -> str:
    value = "auto" if value is None else value
    if value not in SOURCES:
        raise ApiError(400, "bad_request", f"source must be one of {list(SOURCES)}, got {value!r:.40}")
    return value


def _fusion(seq: str, frame: str, source: str = "auto", run_model: bool = True) -> tuple:
    """The loaded frame and its :class:`FrameFusion` (computed once per source, kept with the frame).

    ``run_model`` False: never start Mask R-CNN here (a click must stay fast); only a
    masks file or a fusion already computed answers.  Raises SegmentationUnavailable.
    """
    state = get_state()
    ref = state.dataset.frame(seq, frame)
    loaded = state.frames.get(ref)
    root = state.dataset.sequence(seq).root
    key = resolved_source(root, ref.frame_id, source)
    fusion = loaded.fusion.get(key)
    if fusion is not None:
        return loaded, fusion
    if key == "maskrcnn" and not run_model:
        raise SegmentationUnavailable("Mask R-CNN has not segmented this frame yet")
    with loaded.fusion_lock:  # a second request for the same frame waits for the first's result
        fusion = loaded.fusion.get(key)
        if fusion is None:
            calib = load_calibration(ref)
            image = _image(ref)
            result = segment_frame(root, ref.frame_id, image, source, state.segmenter,
                                   state.cache_dir / "segmentation" / ref.sequence_id)  # the index's id
            fusion = FrameFusion.compute(loaded.points, loaded.ground, image, calib, result.instances, result.source)
            loaded.fusion[key] = fusion
    return loaded, fusion


def _unavailable(exc: Exception) -> ApiError:
    return ApiError(503, "no_segmentation", str(exc))


def clicked_instance_label(seq: str, frame: str, point) -> str | None:
    """The class the camera gives the point nearest a click, or None (no masks, no instance, no keyword)."""
    try:
        loaded, fusion = _fusion(seq, frame, run_model=False)
    except (SegmentationUnavailable, ApiError, CalibrationError):
        return None  # no camera help for this frame: one-click still works
    _, nearest = loaded.index.all_tree.query(np.asarray(point))  # the one-click builds this index anyway
    k = fusion.ids[nearest]
    return keyword_label(fusion.instances[k].class_name) if k >= 0 else None


@bp.post("/segmentation")
def segmentation(seq: str, frame: str):
    """``{source?}`` -> ``{source, instances, point_instances, masked_image_url}``."""
    source = _source(json_object().get("source") if request.get_data(cache=True) else None)
    try:
        _, fusion = _fusion(seq, frame, source)
    except SegmentationUnavailable as exc:
        raise _unavailable(exc) from None
    return jsonify({
        "source": fusion.source,
        "instances": [{"class_name": i.class_name, "score": i.score, "label": keyword_label(i.class_name),
                       "box": list(i.box)} for i in fusion.instances],
        "point_instances": fusion.ids.tolist(),
        "masked_image_url": url_for("fusion.segmentation_image", seq=seq, frame=frame, source=source),
    })


@bp.get("/segmentation.png")
def segmentation_image(seq: str, frame: str):
    try:
        _, fusion = _fusion(seq, frame, _source(request.args.get("source")))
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
    """``{box, source?}`` -> ``{label, score, source, in_fov, crop_url, ...}``; label null when nothing matched.

    The masks vote first (``source`` "masks" or "maskrcnn"); when they give no label the
    crop classifier answers (``source`` "classifier", with its top classes).  503 only
    when neither source can be had.
    """
    state = get_state()
    data = json_object()
    box = BoxAnnotation.from_json(require(data, "box")).box
    source = _source(data.get("source"))
    ref = state.dataset.frame(seq, frame)
    reasons = {}
    try:
        loaded, fusion = _fusion(seq, frame, source)
        image, calib = fusion.image, fusion.calib
        vote = fusion.vote(box, loaded.points)
    except SegmentationUnavailable as exc:
        reasons["segmentation"] = str(exc)
        image, calib, vote = _image(ref), load_calibration(ref), None
    cut = crop(image, box, calib)
    in_fov = cut is not None and cut.size > 0 and (vote is None or vote.in_fov)
    answer = {"label": None, "score": 0.0, "source": None, "in_fov": in_fov,
              "votes": vote.votes if vote else 0, "crop_url": _jpeg_data_url(cut) if in_fov else None}
    if vote is not None and vote.label is not None:
        answer.update(label=vote.label, score=vote.score, source=fusion.source, behind=vote.behind)
    elif in_fov:
        try:
            result = state.classifier.get().classify(cut)
            answer["classifier_top"] = [{"class_name": n, "score": p} for n, p in result.top]
            if result.label is not None:
                answer.update(label=result.label, score=result.score, source="classifier",
                              class_name=result.class_name)
        except (WeightsUnavailable, CheckpointError) as exc:
            reasons["classifier"] = str(exc)
    if vote is None and "classifier" in reasons:
        raise ApiError(503, "no_segmentation", "no camera label source for this frame: "
                       + "; ".join(f"{k}: {v}" for k, v in reasons.items()))
    if reasons:
        answer["unavailable"] = reasons
    return jsonify(answer)
