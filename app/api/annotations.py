"""``GET, PUT /api/frames/<seq>/<frame>/annotation``: the saved boxes, with revisions; their history
and restoring an old revision.  A save names its annotator in ``X-Latte-User`` (the page asks for
the name once and keeps it); the history says who saved each revision and when."""

from __future__ import annotations

import dataclasses

from flask import Blueprint, jsonify

from app.api.requests import json_object, request_user, require, revision_of
from app.state import get_state
from latte.annotation import parse_boxes, parse_regions
from latte.point_labels import PaintedLabels

bp = Blueprint("annotations", __name__, url_prefix="/api/frames/<seq>/<frame>")


@bp.get("/annotation")
def get_annotation(seq: str, frame: str):
    state = get_state()
    state.dataset.frame(seq, frame)  # 404 for ids not in the index
    return jsonify(state.store.load(seq, frame).to_json())


@bp.put("/annotation")
def put_annotation(seq: str, frame: str):
    """``{revision, boxes, dontcare?, deleted?, painted?}``: saves as the next revision, or 409 when
    ``revision`` is stale.

    ``painted``: the frame's hand-painted point labels, ``{indices, semantic, instance}`` (base64 of
    little-endian int32 / uint16 / uint16, :class:`latte.point_labels.PaintedLabels`), replacing the
    saved ones; without it they are kept.  400 where an index lies beyond the scan or an id is unknown.

    Without ``dontcare`` the frame's saved DontCare regions are kept.  ``deleted``: boxes the
    annotator deleted that were never saved (proposed or tracked here, then deleted): remembered
    as deleted with those this save removes, so that nothing is proposed at their place again.
    """
    state = get_state()
    state.dataset.frame(seq, frame)
    data = json_object()
    revision = revision_of(data)
    boxes = parse_boxes(require(data, "boxes"))
    dontcare = parse_regions(data["dontcare"]) if "dontcare" in data else None
    deleted = parse_boxes(data["deleted"]) if "deleted" in data else None
    painted = None
    if "painted" in data:
        painted = PaintedLabels.from_wire(data["painted"], state.settings_of(seq).labels.label_set)
        painted.check_points(len(state.frames.get(state.dataset.frame(seq, frame)).frame.points))
    if state.dataset.sequence(seq).is_sequence:
        boxes = _tracks_for_new_boxes(state.store, seq, frame, revision, boxes)
    saved = state.store.save(seq, frame, revision, boxes, dontcare, user=request_user(), deleted=deleted,
                             painted=painted)
    return jsonify(saved.to_json())


def _tracks_for_new_boxes(store, seq: str, frame: str, revision: int, boxes: list) -> list:
    """``boxes`` with a track id of its own for each box saved here for the first time without one (made
    by a click, proposed, drawn or pasted: its track starts when it is kept).  A saved box whose track
    id the annotator cleared keeps none; a stale save (a 409 to come) spends no id."""
    current = store.load(seq, frame)
    if current.revision != revision:
        return boxes
    known = {b.id for b in current.boxes}
    new = [k for k, b in enumerate(boxes) if b.track_id is None and b.id not in known]
    if not new:
        return boxes
    boxes = list(boxes)
    for k, track in zip(new, store.allocate_track_ids(seq, len(new)), strict=True):
        boxes[k] = dataclasses.replace(boxes[k], track_id=track)
    return boxes


@bp.get("/history")
def history(seq: str, frame: str):
    """``{revisions: [{revision, user, time, boxes}]}``, oldest first (``boxes``: how many)."""
    state = get_state()
    state.dataset.frame(seq, frame)
    return jsonify({"revisions": state.store.revision_list(seq, frame)})


@bp.post("/restore")
def restore(seq: str, frame: str):
    """``{revision, restore}``: revision ``restore``'s boxes saved again as the revision after
    ``revision`` (409 when that is stale; 404 for a revision never saved).  History is never rewritten."""
    state = get_state()
    state.dataset.frame(seq, frame)
    data = json_object()
    saved = state.store.restore(seq, frame, revision_of(data), revision_of(data, "restore"),
                                user=request_user())
    return jsonify(saved.to_json())
