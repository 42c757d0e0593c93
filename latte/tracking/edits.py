"""Edits of a whole track across a recording's frames: the annotator's word on one track, written
into every frame that holds it, each frame a new revision; undone frame by frame from the history.

Each edit answers what it wrote, ``{frame id: (revision before, revision after)}``, so that the
page can undo it as one step (:func:`restore_frames`) and redo it the same way.  ``skip`` names
the frame the page is editing itself (its boxes are the page's until it saves them).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace

from latte.annotation import BoxAnnotation, parse_label
from latte.dataset import Sequence
from latte.geometry import turned_around
from latte.store import AnnotationStore, ConflictError, FrameAnnotation


class TrackEditError(ValueError):
    """The edit cannot be made as asked (nothing was written)."""


@dataclass
class TrackEdit:
    """What an edit wrote: ``written`` frame -> (revision before, revision after); ``track_id``: the
    track the boxes belong to afterwards (a split's new track)."""
    written: dict[str, tuple[int, int]] = field(default_factory=dict)
    track_id: int | None = None

    def to_json(self) -> dict:
        return {"written": {f: list(r) for f, r in self.written.items()}, "track_id": self.track_id}


def _saved_frames(store: AnnotationStore, seq: Sequence, skip: str | None) -> list[str]:
    """The recording's saved frames in frame order, less ``skip``."""
    saved = store.revisions(seq.id)
    return [r.frame_id for r in seq.frames if r.frame_id in saved and r.frame_id != skip]


def _holding(store: AnnotationStore, seq: Sequence, track_ids: set[int],
             skip: str | None) -> dict[str, FrameAnnotation]:
    """The saved frames (less ``skip``) that hold a box of one of ``track_ids``, in frame order."""
    out = {}
    for frame in _saved_frames(store, seq, skip):
        saved = store.load(seq.id, frame)
        if any(b.track_id in track_ids for b in saved.boxes):
            out[frame] = saved
    return out


def _write(store: AnnotationStore, seq: Sequence, frames, change: Callable[[BoxAnnotation], BoxAnnotation],
           track_ids: set[int], user: str | None, edit: TrackEdit) -> TrackEdit:
    """Apply ``change`` to the boxes of ``track_ids`` in ``frames``, one revision a frame that changed
    (a frame without a box of theirs is read and left as it is)."""
    for frame in frames:
        def boxes(current: FrameAnnotation):
            if not any(b.track_id in track_ids for b in current.boxes):
                return None
            return [change(b) if b.track_id in track_ids else b for b in current.boxes]

        saved = store.update(seq.id, frame, boxes, user=user)
        if saved is not None:  # written over the revision before it, read under the store's lock
            edit.written[frame] = (saved.revision - 1, saved.revision)
    return edit


def relabel_track(store: AnnotationStore, seq: Sequence, track_id: int, label: str | None,
                  user: str | None = None, skip: str | None = None) -> TrackEdit:
    """Give every box of ``track_id`` the class ``label`` (None: no class), in every saved frame.
    The annotator said it: a verified box takes it too."""
    label = parse_label(label)
    return _write(store, seq, _saved_frames(store, seq, skip), lambda b: replace(b, label=label), {track_id}, user,
                  TrackEdit(track_id=track_id))


def merge_tracks(store: AnnotationStore, seq: Sequence, keep: int, other: int, user: str | None = None,
                 skip: str | None = None, skip_ids: set[int] | None = None) -> TrackEdit:
    """Make track ``other`` part of track ``keep``: its boxes take ``keep``'s id (their classes are kept:
    relabel the track to make them one).  Refused, with nothing written, where a frame holds boxes of
    both (one object has one box a frame: delete one first); ``skip_ids`` are the track ids of the
    frame ``skip`` as the page holds it, checked the same way."""
    if keep == other:
        raise TrackEditError(f"track {keep} cannot be merged with itself")
    frames = _holding(store, seq, {keep, other}, skip)
    both = [f for f, saved in frames.items() if {keep, other} <= {b.track_id for b in saved.boxes}]
    if skip is not None and skip_ids is not None and {keep, other} <= set(skip_ids):
        both.insert(0, skip)
    if both:
        raise TrackEditError(f"tracks {keep} and {other} both have a box in frame(s) {', '.join(both[:5])}"
                             f"{' and more' if len(both) > 5 else ''}: one object has one box a frame, delete one "
                             "of them first")
    holding = [f for f, s in frames.items() if other in {b.track_id for b in s.boxes}]
    if not holding and not (skip_ids and other in skip_ids):
        raise TrackEditError(f"track {other} has no saved box in this recording")
    return _write(store, seq, holding, lambda b: replace(b, track_id=keep), {other}, user, TrackEdit(track_id=keep))


def split_track(store: AnnotationStore, seq: Sequence, track_id: int, at_frame: str, user: str | None = None,
                skip: str | None = None, new_id: int | None = None) -> TrackEdit:
    """Cut ``track_id`` before ``at_frame``: its boxes from ``at_frame`` on become a new track (an id
    never used before, or ``new_id``, one the page was given for this split)."""
    start = seq.frame(at_frame).index
    frames = _holding(store, seq, {track_id}, skip)
    if not any(seq.frame(f).index < start for f in frames):
        raise TrackEditError(f"track {track_id} has no saved box before frame {at_frame}: there is nothing to split "
                             "it from (give its box another track id instead)")
    later = [f for f in frames if seq.frame(f).index >= start]
    if new_id is None:
        new_id = store.allocate_track_ids(seq.id)[0]
    return _write(store, seq, later, lambda b: replace(b, track_id=new_id), {track_id}, user,
                  TrackEdit(track_id=new_id))


def restore_frames(store: AnnotationStore, seq: Sequence, frames: dict[str, tuple[int, int]],
                   user: str | None = None) -> dict[str, int]:
    """Undo (or redo) an edit: frame -> (its revision now, the revision to bring back), each restored
    as a new revision.  Every frame is checked first: where one was saved since, ConflictError and
    nothing is written.  Returns frame -> the new revision."""
    for frame, (revision, _) in frames.items():
        seq.frame(frame)  # an unknown frame is an error before anything is written
        current = store.load(seq.id, frame).revision
        if current != revision:
            raise ConflictError(seq.id, frame, revision, current)
    return {frame: store.restore(seq.id, frame, revision, old, user=user).revision
            for frame, (revision, old) in frames.items()}


def flip_track_after(store: AnnotationStore, seq: Sequence, track_id: int, from_frame: str,
                     user: str | None = None) -> TrackEdit:
    """Turn the unverified boxes of ``track_id`` in the frames after ``from_frame`` 180 degrees (the
    annotator flipped the track's box in ``from_frame``: the tracker carried the wrong way on); a
    verified box is the annotator's and stays."""
    start = seq.frame(from_frame).index
    later = [f for f in _saved_frames(store, seq, None) if seq.frame(f).index > start]
    return _write(store, seq, later, lambda b: b if b.verified else replace(b, box=turned_around(b.box)), {track_id},
                  user, TrackEdit(track_id=track_id))
