"""A recording's tracks: filled between keyframes, turned round, and edited as one (class, merge,
split), each edit answering what it wrote so that the page undoes it as one step."""

from __future__ import annotations

from flask import Blueprint, jsonify

from app.api.requests import json_object, request_user, require
from app.api.sequences import poses_or_wait
from app.errors import ApiError
from app.state import get_state
from latte.annotation import ValidationError, parse_label, parse_track_id
from latte.tracking.edits import flip_track_after, merge_tracks, relabel_track, restore_frames, split_track
from latte.tracking.interpolate import interpolate_track, save_interpolation

bp = Blueprint("tracks", __name__, url_prefix="/api")


def _track_request(seq: str):
    """The recording (a sequence: a frame set has no tracks, 422), the JSON body and its ``track_id``."""
    sequence = get_state().dataset.sequence(seq)
    if not sequence.is_sequence:
        raise ApiError(422, "not_a_sequence", f"{sequence.id} is a set of unrelated frames: it has no tracks")
    data = json_object()
    track = parse_track_id(require(data, "track_id"))
    if track is None:
        raise ValidationError("track_id must be an integer from 0 to 2^53 - 1, got null")
    return sequence, data, track


@bp.post("/sequences/<seq>/interpolate")
def interpolate(seq: str):
    """``{track_id, save?}`` -> ``{boxes: {frame_id: box}, keyframes, not_refitted, written}``.

    Fills the frames between the track's keyframes (boxes made or verified by hand) along
    its motion in the world frame, each re-fitted on its points keeping the size; source
    "interpolated", unverified.  Nothing is saved unless ``save`` is true: then each box is
    written into its frame as a new revision (``written``), never over a verified box.
    """
    state = get_state()
    sequence, data, track = _track_request(seq)
    save = data.get("save", False)
    if not isinstance(save, bool):
        raise ValidationError(f"save must be true or false, got {save!r:.20}")
    poses = poses_or_wait(sequence, "interpolate again")
    try:
        result = interpolate_track(state.dataset, state.store, state.index_of, seq,
                                   track, poses, state.settings_of(seq).tracking)
    except ValueError as exc:
        raise ApiError(422, "cannot_interpolate", str(exc)) from None
    written = save_interpolation(state.store, seq, result, request_user()) if save else []
    return jsonify({"boxes": {f: b.to_json() for f, b in result.boxes.items()}, "keyframes": result.keyframes,
                    "not_refitted": result.not_refitted, "written": written})


@bp.post("/sequences/<seq>/flip_track")
def flip_track(seq: str):
    """``{track_id, from_frame}`` -> ``{written: [frame], revisions: {frame: [before, after]}}``: the
    track's unverified boxes in the frames after ``from_frame`` turned 180 degrees (the page flipped
    its box there), each frame a new revision (undone with ``restore_frames``); a verified box stays."""
    state = get_state()
    sequence, data, track = _track_request(seq)
    start = require(data, "from_frame")
    if not isinstance(start, str):
        raise ValidationError(f"from_frame must be a frame id string, got {start!r:.40}")
    ref = state.dataset.frame(seq, start)
    edit = flip_track_after(state.store, sequence, track, ref.frame_id, request_user())
    return jsonify({"written": list(edit.written), "revisions": edit.to_json()["written"]})


def _skip(sequence, data: dict) -> tuple[str | None, set[int] | None]:
    """The frame the page edits itself (``skip``, its boxes the page's) and the track ids it holds there."""
    skip = data.get("skip")
    if skip is None:
        return None, None
    if not isinstance(skip, str):
        raise ValidationError(f"skip must be a frame id string, got {skip!r:.40}")
    sequence.frame(skip)
    ids = data.get("skip_track_ids", [])
    if not isinstance(ids, list) or len(ids) > 10_000:
        raise ValidationError("skip_track_ids must be a list of track ids")
    return skip, {t for t in (parse_track_id(v, "skip_track_ids") for v in ids) if t is not None}


@bp.post("/sequences/<seq>/tracks/relabel")
def relabel(seq: str):
    """``{track_id, label, skip?}`` -> ``{written: {frame: [revision before, after]}, track_id}``: every
    saved box of the track takes the class (null: none), verified ones too; ``skip``: the frame the
    page changes itself."""
    state = get_state()
    sequence, data, track = _track_request(seq)
    label = parse_label(require(data, "label"))
    skip, _ = _skip(sequence, data)
    return jsonify(relabel_track(state.store, sequence, track, label, request_user(), skip).to_json())


@bp.post("/sequences/<seq>/tracks/merge")
def merge(seq: str):
    """``{track_id, into, skip?, skip_track_ids?}`` -> ``{written, track_id}``: track ``track_id``'s
    boxes take the id ``into``.  422 ``cannot_edit_track``, nothing written, where a frame holds
    boxes of both."""
    state = get_state()
    sequence, data, track = _track_request(seq)
    into = parse_track_id(require(data, "into"), "into")
    if into is None:
        raise ValidationError("into must be a track id, got null")
    skip, ids = _skip(sequence, data)
    return jsonify(merge_tracks(state.store, sequence, into, track, request_user(), skip, ids).to_json())


@bp.post("/sequences/<seq>/tracks/split")
def split(seq: str):
    """``{track_id, at_frame, skip?}`` -> ``{written, track_id}``: the track's boxes from ``at_frame``
    on become a new track (``track_id`` in the answer)."""
    state = get_state()
    sequence, data, track = _track_request(seq)
    at = require(data, "at_frame")
    if not isinstance(at, str):
        raise ValidationError(f"at_frame must be a frame id string, got {at!r:.40}")
    at = state.dataset.frame(seq, at).frame_id
    skip, _ = _skip(sequence, data)
    return jsonify(split_track(state.store, sequence, track, at, request_user(), skip).to_json())


@bp.post("/sequences/<seq>/restore_frames")
def restore(seq: str):
    """``{frames: {frame: [revision now, revision to bring back]}}`` -> ``{revisions: {frame: new}}``:
    an edit of several frames undone (or redone) as one; 409, nothing written, where a frame was
    saved since."""
    state = get_state()
    sequence = state.dataset.sequence(seq)
    frames = require(json_object(), "frames")
    if not isinstance(frames, dict) or len(frames) > len(sequence.frames):
        raise ValidationError("frames must be an object of frame id -> [revision now, revision to restore]")
    wanted = {}
    for frame, pair in frames.items():
        if (not isinstance(pair, list) or len(pair) != 2
                or any(isinstance(v, bool) or not isinstance(v, int) or v < 0 for v in pair)):
            raise ValidationError(f"frames[{frame!r:.40}] must be [revision now, revision to restore], two "
                                  "non-negative integers")
        wanted[state.dataset.frame(seq, frame).frame_id] = (pair[0], pair[1])
    if not wanted:
        raise ApiError(400, "bad_request", "frames names no frame")
    return jsonify({"revisions": restore_frames(state.store, sequence, wanted, request_user())})
