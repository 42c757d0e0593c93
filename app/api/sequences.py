"""Sequences: what recordings there are, how far their annotation is, and their export."""

from __future__ import annotations

import io
import zipfile

from flask import Blueprint, Response, jsonify, request

from app.errors import ApiError
from app.state import get_state
from latte.exchange import FORMATS, export_sequence
from latte.labels.classes import CLASSES
from latte.oneclick import SIZE_PRIORS

bp = Blueprint("sequences", __name__, url_prefix="/api")


@bp.get("/sequences")
def list_sequences():
    state = get_state()
    out = []
    for seq in state.dataset.sequences.values():
        out.append({
            "id": seq.id,
            "layout": seq.layout,
            "kind": "sequence" if seq.is_sequence else "frames",  # frames: unrelated, nothing is tracked
            "frames": seq.frame_ids,
            "has_images": seq.has_images,
            "has_calibration": seq.has_calibration,
            "revisions": state.store.revisions(seq.id),
        })
    return jsonify({"sequences": out})


@bp.get("/sequences/<seq>/poses")
def poses(seq: str):
    """``{source: "oxts" | "odometry", poses: {frame_id: [16 numbers, row-major T_world_velo]}}``.

    Without OXTS the poses come from LiDAR odometry (KISS-ICP), computed once in the
    background and kept on disk: while it runs this answers 202 ``{state: "computing",
    done, total}``.  A set of unrelated frames has none: 422.
    """
    state = get_state()
    sequence = state.dataset.sequence(seq)
    if not sequence.is_sequence:
        raise ApiError(422, "not_a_sequence", f"{sequence.id} is a set of unrelated frames: it has no poses")
    try:
        answer = state.poses.get(sequence)
    except RuntimeError as exc:
        raise ApiError(500, "odometry_failed", str(exc)) from None
    if isinstance(answer, tuple):
        done, total = answer
        return jsonify({"state": "computing", "done": done, "total": total}), 202
    return jsonify(answer.to_json())


@bp.get("/classes")
def classes():
    """``{classes, size_priors}``: the label classes and the size prior (l, w, h) of those that have one."""
    return jsonify({"classes": list(CLASSES), "size_priors": {k: list(v) for k, v in SIZE_PRIORS.items()}})


@bp.get("/sequences/<seq>/export")
def export(seq: str):
    """``?format=kitti|kitti_tracking|json``: the sequence's saved labels as a zip download.

    What was not written (boxes without a label, outside the camera) is listed in
    ``export_notes.txt`` inside the zip and counted in the ``X-Export-Notes`` header; boxes
    written with a change (a track id given) are listed there too.
    """
    state = get_state()
    fmt = request.args.get("format", "kitti")
    if fmt not in FORMATS:
        raise ApiError(400, "bad_request", f"unknown format {fmt!r:.40}; choose one of {', '.join(FORMATS)}")
    result = export_sequence(state.dataset, state.store, seq, fmt)
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in sorted(result.files.items()):
            archive.writestr(name, data)
        lines = [f"not written: {n}" for n in result.notes] + [f"written: {r}" for r in result.remarks]
        if lines:
            archive.writestr("export_notes.txt", "\n".join(lines) + "\n")
    response = Response(buffer.getvalue(), mimetype="application/zip")
    response.headers["Content-Disposition"] = f'attachment; filename="{seq}-{fmt}.zip"'
    response.headers["X-Export-Notes"] = str(len(result.notes))
    return response
