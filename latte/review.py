"""What is left to check in a sequence: every track's state frame by frame, and the unverified boxes.

The overview has one row per track and one cell per frame: verified (an annotator accepted
or made the box), machine-made (tracked, proposed, interpolated or one-clicked, unchecked),
predicted (tracked but not re-found on the points), missing (no box, between the track's
first and last boxes) or outside the track's span.  Summaries are kept per frame and
revision, so a second look reads only the frames saved since the first.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

from latte.annotation import BoxAnnotation
from latte.dataset import Sequence
from latte.geometry import bev_iou
from latte.store import AnnotationStore

# One character per cell, in the JSON answer and the page.
VERIFIED, MACHINE, PREDICTED, MISSING, OUTSIDE = "v", "m", "p", "-", "."
STATES = {VERIFIED: "verified", MACHINE: "machine-made", PREDICTED: "predicted", MISSING: "missing",
          OUTSIDE: "outside the track"}


def box_state(box: BoxAnnotation) -> str:
    """A saved box's review state: VERIFIED, PREDICTED or MACHINE."""
    if box.verified:
        return VERIFIED
    return PREDICTED if box.attributes.get("predicted") else MACHINE


@dataclass(frozen=True)
class _FrameSummary:
    revision: int
    boxes: tuple[tuple[str, int | None, str | None, str], ...]  # (box id, track id, label, state), saved order
    twins: tuple[tuple[str, str], ...] = ()  # pairs of box ids that are one object (BEV IoU over TWIN_IOU)


TWIN_IOU = 0.5  # two boxes of a frame overlapping this much (bird's eye) are one object boxed twice


def _twins(boxes) -> tuple[tuple[str, str], ...]:
    """Pairs of boxes of one frame that box one object twice."""
    out = []
    for i, a in enumerate(boxes):
        for b in boxes[i + 1:]:
            if abs(a.box.center[0] - b.box.center[0]) < 10 and abs(a.box.center[1] - b.box.center[1]) < 10 \
                    and bev_iou(a.box, b.box) > TWIN_IOU:
                out.append((a.id, b.id))
    return tuple(out)


class ReviewIndex:
    """Per-frame summaries of a store's saved boxes, re-read only where the revision changed."""

    def __init__(self, store: AnnotationStore):
        self.store = store
        self._lock = threading.Lock()
        self._frames: dict[tuple[str, str], _FrameSummary] = {}

    def _summary(self, sequence: str, frame: str, revision: int) -> _FrameSummary:
        key = (sequence, frame)
        with self._lock:
            known = self._frames.get(key)
        if known is not None and known.revision == revision:
            return known
        saved = self.store.load(sequence, frame)
        summary = _FrameSummary(saved.revision, tuple((b.id, b.track_id, b.label, box_state(b)) for b in saved.boxes),
                                _twins(saved.boxes))
        with self._lock:
            self._frames[key] = summary
        return summary

    def overview(self, sequence: Sequence) -> dict:
        """``{frames, tracks: [{track_id, label, cells}], untracked: [{frame, box_id, state}],
        unverified: {frame: [box ids]}, twins: {frame: [[box id, box id]]}, counts: {state name: n}}``;
        ``cells`` is one character a frame (see STATES), the label the track's latest; ``twins``: two
        boxes of one object in a frame."""
        revisions = self.store.revisions(sequence.id)
        frames = sequence.frame_ids
        tracks: dict[int, dict] = {}
        untracked, unverified, twins = [], {}, {}
        counts = dict.fromkeys(STATES.values(), 0)
        del counts[STATES[OUTSIDE]]
        for k, frame in enumerate(frames):
            revision = revisions.get(frame, 0)
            if revision == 0:
                continue
            summary = self._summary(sequence.id, frame, revision)
            if summary.twins:
                twins[frame] = [list(pair) for pair in summary.twins]
            for box_id, track_id, label, state in summary.boxes:
                counts[STATES[state]] += 1
                if state != VERIFIED:
                    unverified.setdefault(frame, []).append(box_id)
                if track_id is None:
                    untracked.append({"frame": frame, "box_id": box_id, "state": STATES[state]})
                    continue
                row = tracks.setdefault(track_id, {"cells": {}, "label": label})
                row["cells"][k] = state
                row["label"] = label if label is not None else row["label"]
        rows = []
        for track_id in sorted(tracks, key=lambda t: (min(tracks[t]["cells"]), t)):
            cells = tracks[track_id]["cells"]
            first, last = min(cells), max(cells)
            line = [OUTSIDE] * len(frames)
            for k in range(first, last + 1):
                line[k] = cells.get(k, MISSING)
            counts[STATES[MISSING]] += line.count(MISSING)
            rows.append({"track_id": track_id, "label": tracks[track_id]["label"], "cells": "".join(line)})
        return {"frames": frames, "tracks": rows, "untracked": untracked, "unverified": unverified,
                "twins": twins, "counts": counts}
