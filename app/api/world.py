"""The static world of a drive, painted once (:mod:`latte.world`, :mod:`latte.world_labels`).

``GET /api/frames/<seq>/<frame>/world`` serves the stretch of the drive that holds the frame, its
scans' static points aggregated through the poses and voxel-thinned, in the frame's LiDAR coordinates,
with the labels painted on it; ``PUT /api/sequences/<seq>/world`` saves what the page painted there.
Each scan then takes the label of where its static points lie (``POST .../point_labels``, the exports).
"""

from __future__ import annotations

import numpy as np
from flask import Blueprint, jsonify, request

from app.api.requests import json_object, revision_of
from app.api.sequences import poses_or_wait
from app.errors import ApiError
from app.state import get_state
from latte.annotation import ValidationError
from latte.point_labels import PaintedLabels, base64_of
from latte.world import FACTORS, FINE
from latte.world_labels import pose_shift
from latte.world_scans import stretch_frames, world_poses

bp = Blueprint("world", __name__, url_prefix="/api")
POSE_SLACK = 0.05  # m: poses that moved the world's points more than this since they were painted are said so
WORLD_BODY_LIMIT = 48 * 1024 * 1024  # a world save's body: some 4 million painted points


def _poses(sequence) -> dict:
    """The drive's poses; 422 for a set of unrelated frames or failed odometry, 503 while they are computed."""
    if not sequence.is_sequence:
        raise ApiError(422, "not_a_sequence", f"{sequence.id} is a set of unrelated frames: it has no world to "
                       "paint (each frame is painted on its own)")
    return world_poses(sequence, poses_or_wait(sequence, "ask for the world again"))


def _factor(voxel) -> int | None:
    """The display voxel asked for (metres; None or "auto": as many points as the page paints briskly)."""
    if voxel in (None, "", "auto"):
        return None
    try:
        factor = round(float(voxel) / FINE)
        exact = abs(factor * FINE - float(voxel)) < 1e-9
    except (TypeError, ValueError, OverflowError):
        factor, exact = 0, False
    if factor not in FACTORS or not exact or isinstance(voxel, bool):
        raise ValidationError(f"voxel must be auto or one of {', '.join(f'{f * FINE:.2f}' for f in FACTORS)} (m), "
                              f"got {voxel!r:.20}")
    return factor


def _stretch(seq: str, frame: str, voxel=None):
    state = get_state()
    sequence = state.dataset.sequence(seq)
    state.dataset.frame(seq, frame)  # 404 for an unknown frame
    poses = _poses(sequence)
    index, frames = stretch_frames(sequence, poses, frame)
    world = state.worlds.get(sequence, frames, state.store, poses, state.settings_of(seq), _factor(voxel))
    return sequence, poses, index, world


@bp.get("/frames/<seq>/<frame>/world")
def get_world(seq: str, frame: str):
    """``?voxel=auto|0.1|0.15|0.2|...`` (m; auto: the smallest that keeps the stretch within about a scan's
    points) -> ``{stretch: {index, frames, voxel}, points, ground, first_pass, painted, revision, token, label_set}``:
    ``points`` base64 of little-endian float32 (M x 4: x, y, z in this frame's LiDAR coordinates,
    reflectance), ``ground`` of uint8 (M), ``first_pass`` ``{semantic, instance}`` (uint16: the ground's
    label on the ground), ``painted`` ``{indices, semantic, instance}`` the points painted before (the
    labels most of each point's 5 cm voxels carry).  ``token`` names these points: a save sends it back."""
    state = get_state()
    _, poses, index, world = _stretch(seq, frame, request.args.get("voxel"))
    labels = state.settings_of(seq).labels.label_set
    saved = state.world_labels.load(seq)
    semantic, instance, held = saved.of_cloud(world)
    painted = np.nonzero(held)[0]
    first = np.where(world.ground, labels.ground, 0).astype("<u2")
    shift = pose_shift(saved.poses, poses) if len(saved) else None
    warning = (f"the world's labels were painted with other poses (the odometry was computed again, or the "
               f"drive's OXTS came): they may lie up to {shift:.2f} m off" if shift is not None and shift > POSE_SLACK
               else None)
    return jsonify({
        "stretch": {"index": index, "frames": list(world.frames), "voxel": world.voxel},
        "points": base64_of(world.in_frame(poses[frame]).astype("<f4")),
        "ground": base64_of(world.ground.astype(np.uint8)),
        "first_pass": {"semantic": base64_of(first), "instance": base64_of(np.zeros(len(world), "<u2"))},
        "painted": PaintedLabels(painted, semantic[painted], instance[painted]).to_wire(),
        "revision": saved.revision, "token": world.token, "label_set": labels.to_json(), "warning": warning})


@bp.put("/sequences/<seq>/world")
def put_world(seq: str):
    """``{frame, voxel?, token, revision, painted: {indices, semantic, instance}}``: the painted points of the
    stretch served for ``frame`` (at ``voxel``, as it was asked for; all of them: its points not named are
    no longer painted) saved as the world's next revision -> ``{revision, voxels}``.  409 when another save
    came in between (``revision``) or the stretch's points changed since they were served (a box saved in
    one of its scans: ``token``)."""
    state = get_state()
    state.dataset.sequence(seq)  # 404 for an unknown recording, before its settings are asked for
    # A stretch's painted points come whole (about 11 bytes a point): more than a frame's save may carry.
    request.max_content_length = max(request.max_content_length or 0, WORLD_BODY_LIMIT)
    data = json_object()
    missing = [k for k in ("frame", "token", "revision", "painted") if k not in data]
    if missing:
        raise ValidationError(f"a world save needs {', '.join(missing)}")
    revision = revision_of(data)
    if not isinstance(data["frame"], str) or not isinstance(data["token"], str):
        raise ValidationError("frame and token must be strings")
    labels = state.settings_of(seq).labels.label_set
    painted = PaintedLabels.from_wire(data["painted"], labels)
    _, poses, _, world = _stretch(seq, data["frame"], data.get("voxel"))
    if data["token"] != world.token:
        raise ApiError(409, "stale_world", "the stretch's points changed since the page was given them (a box was "
                       "saved in one of its scans): load the world again and paint there")
    painted.check_points(len(world))
    updated = state.world_labels.load(seq).painted_on(world, painted.indices, painted.semantic, painted.instance)
    saved = state.world_labels.save(seq, revision, updated, poses)
    return jsonify({"revision": saved.revision, "voxels": len(saved)})
