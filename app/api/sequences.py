"""Sequences: what recordings there are, how far their annotation is, and their export."""

from __future__ import annotations

import io
import zipfile

from flask import Blueprint, Response, jsonify, request

from app.errors import ApiError
from app.state import get_state
from latte.exchange import FORMATS, export_sequence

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
    done, total}``.  A frame whose scan cannot be read has no pose (``gaps``: frame -> why);
    where odometry fails on the data as it is, every request says so (422) until the data changes.
    A set of unrelated frames has none: 422.
    """
    state = get_state()
    sequence = state.dataset.sequence(seq)
    if not sequence.is_sequence:
        raise ApiError(422, "not_a_sequence", f"{sequence.id} is a set of unrelated frames: it has no poses")
    try:
        answer = state.poses.get(sequence)
    except RuntimeError as exc:
        raise ApiError(422, "odometry_failed", str(exc)) from None
    if isinstance(answer, tuple):
        done, total = answer
        return jsonify({"state": "computing", "done": done, "total": total}), 202
    return jsonify(answer.to_json())


def poses_or_wait(sequence, then: str):
    """The sequence's poses for a request that needs them: a 422 where odometry failed on its data, a 503
    ``{done, total, retry_after}`` while they are computed (``then``: what to do again in a moment)."""
    state = get_state()
    poses = state.poses.ready(sequence)
    if poses is not None:
        return poses
    try:
        answer = state.poses.get(sequence)
    except RuntimeError as exc:
        raise ApiError(422, "odometry_failed", str(exc)) from None
    if isinstance(answer, tuple):
        raise ApiError(503, "poses_computing", f"the sensor's poses are being computed ({answer[0]} of "
                       f"{answer[1]} frames): {then} in a moment", retry_after=2, done=answer[0], total=answer[1])
    return answer


@bp.get("/sequences/<seq>/review")
def review(seq: str):
    """``{frames, tracks: [{track_id, label, cells}], untracked, unverified: {frame: [box ids]}, counts}``:
    what is left to check.  ``cells``: one character a frame, "v" verified, "m" machine-made
    (tracked, proposed, interpolated, one-clicked; unchecked), "p" predicted (not re-found), "-"
    missing (between the track's first and last boxes), "." outside the track.  Saved boxes only."""
    state = get_state()
    return jsonify(state.review.overview(state.dataset.sequence(seq)))


@bp.get("/sequences/<seq>/export")
def export(seq: str):
    """``?format=kitti|kitti_tracking|json|sustechpoints[&verified_only=1]``: the sequence's saved labels as a
    zip download (``verified_only``: only boxes verified, drawn by hand or imported).

    What was not written (boxes without a label, outside the camera) is listed in
    ``export_notes.txt`` inside the zip and counted in the ``X-Export-Notes`` header; boxes
    written with a change (a track id given) are listed there too.
    """
    state = get_state()
    fmt = request.args.get("format", "kitti")
    if fmt not in FORMATS:
        raise ApiError(400, "bad_request", f"unknown format {fmt!r:.40}; choose one of {', '.join(FORMATS)}")
    only = request.args.get("verified_only", "0")
    if only not in ("0", "1", "true", "false"):
        raise ApiError(400, "bad_request", f"verified_only must be 1 or 0, got {only!r:.20}")
    result = export_sequence(state.dataset, state.store, seq, fmt, verified_only=only in ("1", "true"))
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in sorted(result.files.items()):
            archive.writestr(name, data)
        lines = [f"not written: {n}" for n in result.notes] + [f"written: {r}" for r in result.remarks]
        lines += [result.summary()] if result.summary() else []
        if lines:
            archive.writestr("export_notes.txt", "\n".join(lines) + "\n")
    response = Response(buffer.getvalue(), mimetype="application/zip")
    response.headers["Content-Disposition"] = f'attachment; filename="{seq}-{fmt}.zip"'
    response.headers["X-Export-Notes"] = str(len(result.notes))
    response.headers["X-Export-Unchecked"] = str(result.unchecked)  # written, or left out with verified_only
    return response
