"""Point-wise labels: ``POST /api/frames/<seq>/<frame>/point_labels`` answers a frame's labels as the
page shows them, the first pass from the boxes it has with the saved painted points, and the
recording's label set; the painted points are saved with the boxes (``PUT .../annotation``
``painted``).  ``GET /api/point_labels`` is the label set of the settings file (a recording's own
``latte.toml`` may set another)."""

from __future__ import annotations

from flask import Blueprint, jsonify

from app.api.fusion import frame_fusion_or_none
from app.api.requests import json_object
from app.state import get_state
from latte.annotation import parse_boxes
from latte.point_labels import MaskLabels, base64_of, first_pass
from latte.world_scans import world_of_scan, world_poses

bp = Blueprint("point_labels", __name__, url_prefix="/api")


@bp.get("/point_labels")
def label_set():
    """``{labels: [{id, name, colour}], paint: [ids the page paints with], classes: {box class: id}, ground}``."""
    return jsonify(get_state().defaults.labels.label_set.to_json())


@bp.post("/frames/<seq>/<frame>/point_labels")
def frame_labels(seq: str, frame: str):
    """``{boxes?}`` -> ``{first_pass: {semantic, instance}, painted: {indices, semantic, instance}, revision,
    label_set}``:
    the labels the points get from ``boxes`` (the page's; the saved ones without), the frame's masks file
    (the camera's masks on its points, where it has one), the drive's painted world (``PUT
    /api/sequences/<seq>/world``) and the ground, base64
    of little-endian uint16 (N each), and the saved hand-painted points (those win over the first pass)."""
    state = get_state()
    ref = state.dataset.frame(seq, frame)
    data = json_object()
    saved = state.store.load(seq, frame)
    boxes = parse_boxes(data["boxes"]) if "boxes" in data else list(saved.boxes)
    served = state.frames.get(ref)
    fusion = frame_fusion_or_none(seq, frame, run_model=False)  # the masks file's, or masks already computed
    masks = None
    if fusion is not None and fusion.source == "masks":  # the export reads the masks file too: one answer
        masks = MaskLabels.of(fusion)
    labels = state.settings_of(seq).labels.label_set
    sequence = state.dataset.sequence(seq)
    poses = state.poses.ready(sequence) if sequence.is_sequence else None  # a painted world had them: not computed
    world = world_of_scan(state.world_labels.load(seq), served.frame.points,
                          world_poses(sequence, poses) if poses is not None else None, frame)
    semantic, instance = first_pass(served.frame.points, served.frame.ground, boxes, masks, labels, world)
    wire = {"semantic": base64_of(semantic.astype("<u2")), "instance": base64_of(instance.astype("<u2"))}
    return jsonify({"first_pass": wire, "painted": state.store.painted(saved).to_wire(), "revision": saved.revision,
                    "label_set": labels.to_json()})
