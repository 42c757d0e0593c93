"""Export a sequence's saved annotations as label files (KITTI object, KITTI tracking, JSON,
SUSTechPOINTS), saying what was left out and what went out unchecked."""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace

from latte.dataset import Dataset, Sequence, load_calibration
from latte.exchange.common import check_format, frame_number, image_size, read_scan
from latte.exchange.kitti_object import NotWritten, human_fields, to_kitti_object
from latte.labels.formats import JSON_FORMAT
from latte.labels.kitti import (
    KittiObject,
    dontcare_object,
    format_label_line,
)
from latte.labels.tracking import TrackedObject, format_tracking_line, truncation_level
from latte.provenance import checked
from latte.settings import Settings
from latte.store import AnnotationStore


@dataclass
class ExportResult:
    """The files of an export (relative path -> bytes), what was left out and why (``notes``), and
    what was written with a change worth saying (``remarks``: a track id given to a box without one)."""

    files: dict[str, bytes] = field(default_factory=dict)  # or the caller's mapping (export_sequence's files)
    notes: list[str] = field(default_factory=list)
    remarks: list[str] = field(default_factory=list)
    unchecked: int = 0  # boxes no person made or verified: written, or (verified_only) left out
    verified_only: bool = False

    def summary(self) -> str:
        """What went out unchecked, or was left out for it, in a line (empty when nothing was)."""
        if not self.unchecked:
            return ""
        if self.verified_only:
            return f"{self.unchecked} unchecked box(es) left out (--verified-only: machine-made and not verified)"
        return (f"{self.unchecked} unchecked machine-made box(es) written (tracked, proposed, interpolated or "
                "one-clicked, never verified): --verified-only leaves them out")


def _saved_frames(store: AnnotationStore, seq: Sequence):
    for ref in seq.frames:
        ann = store.load(seq.id, ref.frame_id)
        if ann.revision > 0:
            yield ref, ann


def _occlusion_of(ref, settings):
    """A frame's occlusion levels from its scan's rays, box by box; the scan read once, when first asked,
    as the server reads it (the recording's ``settings``: the page's auto level is the same)."""
    rays = []

    def occlusion(box) -> int:
        if not rays:
            from latte.dataset import DatasetError
            from latte.occlusion import RayImage

            try:
                frame = read_scan(ref, settings)
                rays.append(RayImage(frame.points, frame.ground))
            except DatasetError:
                rays.append(None)  # an unreadable scan: KITTI's "unknown" (3) for its boxes
        return rays[0].occlusion(box).level if rays[0] is not None else 3

    return occlusion


def _text(lines: list[str]) -> bytes:
    return ("\n".join(lines) + "\n" if lines else "").encode()


def export_sequence(dataset: Dataset, store: AnnotationStore, sequence_id: str, fmt: str,
                    verified_only: bool = False, with_scans: bool = False, progress=None, files=None,
                    skip=None) -> ExportResult:
    """Export a sequence's saved frames in ``fmt``; frames never saved are left out.  Boxes no person
    made or verified (:func:`checked`) are counted in ``unchecked``; ``verified_only`` leaves them out.
    ``semantickitti``: the point labels (:mod:`latte.exchange.semantic`), with the scans where
    ``with_scans``; ``json`` carries each frame's point labels (``point_labels``, base64 uint16 arrays);
    ``sustechpoints`` with ``with_scans`` writes the scans as ``lidar/<frame>.pcd`` with ``label`` and
    ``instance`` fields; ``progress(done, total)`` is told after each frame.  ``files``: where the files go
    (a mapping: the CLI's writes each to disk as it comes; default a dict in the result);
    ``skip(frame, revision)``: semantickitti leaves out the frames it answers True for (written before)."""
    check_format(fmt)
    seq = dataset.sequence(sequence_id)
    saved = list(_saved_frames(store, seq))
    result = ExportResult(verified_only=verified_only)
    if files is not None:
        result.files = files
    result.unchecked = sum(1 for _, ann in saved for b in ann.boxes if not checked(b))
    if verified_only:
        saved = [(ref, replace(ann, boxes=tuple(b for b in ann.boxes if checked(b)))) for ref, ann in saved]
    if fmt == "json":
        from latte.exchange.semantic import frames_labelled, labels_wire

        frames = {ref.frame_id: {"revision": ann.revision, "boxes": [b.to_json() for b in ann.boxes],
                                 "dontcare": [list(r) for r in ann.dontcare]} for ref, ann in saved}
        for ref, _, _, semantic, instance in frames_labelled(store, seq, saved, result.notes):
            frames[ref.frame_id]["point_labels"] = labels_wire(semantic, instance)
        doc = {"format": JSON_FORMAT, "version": 1, "sequence": seq.id, "frames": frames}
        result.files[f"{seq.id}.json"] = json.dumps(doc, indent=1, allow_nan=False).encode()
        return result
    if fmt == "semantickitti":
        from latte.exchange.semantic import export_labels

        export_labels(store, seq, saved, with_scans, result.files, progress, skip)
        return result
    if fmt == "sustechpoints":  # in the point cloud's own frame: no camera needed
        from latte.labels.sustech import to_object

        for ref, ann in saved:
            objects = [to_object(b) for b in ann.boxes]
            result.files[f"label/{ref.frame_id}.json"] = json.dumps(objects, indent=1, allow_nan=False).encode()
        if with_scans:  # the scene's lidar/<frame>.pcd, each point with its label and instance
            from latte.exchange.semantic import frames_labelled, labelled_pcd

            for ref, _, points, semantic, instance in frames_labelled(store, seq, saved, result.notes):
                result.files[f"lidar/{ref.frame_id}.pcd"] = labelled_pcd(points, semantic, instance)
        return result
    tracks = [b.track_id for _, ann in saved for b in ann.boxes if b.track_id is not None]
    next_track = max(tracks, default=-1) + 1
    tracking_lines: list[str] = []
    settings = Settings().for_recording(seq.root)
    for ref, ann in saved:
        calib = load_calibration(ref)
        size = image_size(ref, calib)
        occlusion = _occlusion_of(ref, settings)
        objects: list[tuple[int, KittiObject]] = []  # (track id, object with truncation as tracking writes it)
        for box in ann.boxes:
            try:
                obj = to_kitti_object(box, calib, size, occlusion)
            except NotWritten as exc:
                result.notes.append(f"{seq.id}/{ref.frame_id}: {exc}")
                continue
            track = box.track_id
            if track is None and fmt == "kitti_tracking":
                track, next_track = next_track, next_track + 1
                result.remarks.append(f"{seq.id}/{ref.frame_id}: box {box.id} has no track id; "
                                      f"written as track {track}")
            if fmt == "kitti_tracking" and "level" not in (human_fields(box) or {}):
                obj = KittiObject(**{**obj.__dict__, "truncated": float(truncation_level(obj.truncated))})
            objects.append((track, obj))
        objects += [(-1, dontcare_object(region)) for region in ann.dontcare]
        if fmt == "kitti":
            result.files[f"label_2/{ref.frame_id}.txt"] = _text([format_label_line(o) for _, o in objects])
        else:
            number = frame_number(seq, ref)
            tracking_lines += [format_tracking_line(TrackedObject(number, t, o)) for t, o in objects]
    if fmt == "kitti_tracking":
        result.files[f"label_02/{seq.id}.txt"] = _text(tracking_lines)
    return result
