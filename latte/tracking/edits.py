"""Edits of a whole track across a recording's frames, made where the annotator corrected one box."""

from __future__ import annotations

from dataclasses import replace

from latte.dataset import Sequence
from latte.geometry import turned_around
from latte.store import AnnotationStore


def flip_track_after(store: AnnotationStore, seq: Sequence, track_id: int, from_frame: str,
                     user: str | None = None) -> list[str]:
    """Turn the unverified boxes of ``track_id`` in the frames after ``from_frame`` 180 degrees (the
    annotator flipped the track's box in ``from_frame``: the tracker carried the wrong way on); a
    verified box is the annotator's and stays.  Returns the frames written."""
    start = seq.frame(from_frame).index
    written = []
    for ref in seq.frames[start + 1:]:
        def change(current):
            if not any(b.track_id == track_id and not b.verified for b in current.boxes):
                return None
            return [replace(b, box=turned_around(b.box)) if b.track_id == track_id and not b.verified else b
                    for b in current.boxes]

        if store.update(seq.id, ref.frame_id, change, user=user) is not None:
            written.append(ref.frame_id)
    return written
