"""``GET /api/sequences``: what recordings there are and how far their annotation is."""

from __future__ import annotations

from flask import Blueprint, jsonify

from app.state import get_state

bp = Blueprint("sequences", __name__, url_prefix="/api")


@bp.get("/sequences")
def list_sequences():
    state = get_state()
    out = []
    for seq in state.dataset.sequences.values():
        out.append({
            "id": seq.id,
            "layout": seq.layout,
            "frames": seq.frame_ids,
            "has_images": seq.has_images,
            "has_calibration": seq.has_calibration,
            "revisions": state.store.revisions(seq.id),
        })
    return jsonify({"sequences": out})
