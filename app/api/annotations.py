"""``GET, PUT /api/frames/<seq>/<frame>/annotation``: the saved boxes, with revisions."""

from __future__ import annotations

from flask import Blueprint, jsonify

from app.api.requests import json_object, require
from app.errors import ApiError
from app.state import get_state
from latte.annotation import parse_boxes, parse_regions

bp = Blueprint("annotations", __name__, url_prefix="/api/frames/<seq>/<frame>")


@bp.get("/annotation")
def get_annotation(seq: str, frame: str):
    state = get_state()
    state.dataset.frame(seq, frame)  # 404 for ids not in the index
    return jsonify(state.store.load(seq, frame).to_json())


@bp.put("/annotation")
def put_annotation(seq: str, frame: str):
    """``{revision, boxes, dontcare?}``: saves as the next revision, or 409 when ``revision`` is stale.

    Without ``dontcare`` the frame's saved DontCare regions are kept.
    """
    state = get_state()
    state.dataset.frame(seq, frame)
    data = json_object()
    revision = require(data, "revision")
    if isinstance(revision, bool) or not isinstance(revision, int) or revision < 0:
        raise ApiError(400, "bad_request", f"revision must be a non-negative integer, got {revision!r:.40}")
    boxes = parse_boxes(require(data, "boxes"))
    dontcare = parse_regions(data["dontcare"]) if "dontcare" in data else None
    saved = state.store.save(seq, frame, revision, boxes, dontcare)
    return jsonify(saved.to_json())
