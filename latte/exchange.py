"""Export saved annotations to label files, and import existing labels as a start.

Formats: ``kitti`` (object ``label_2/<frame>.txt``, camera frame through each
frame's calibration), ``kitti_tracking`` (``label_02/<sequence>.txt`` with frame
and track ids) and ``json`` (the store's own format, lossless).

What only a human can know (the hand-drawn 2D box, truncation, occlusion) is
kept from an import in the box's ``attributes["kitti"]`` together with the box
it belonged to; an export writes those values back while the box is unchanged,
and computes the 2D box and truncation by projection otherwise.  Boxes without a
label, or outside the camera's view for the object format, are reported and not
written: no class is ever made up.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from PIL import Image

from latte.annotation import BoxAnnotation, ValidationError, parse_boxes, parse_regions
from latte.calibration import KITTI_IMAGE_SIZE, Calibration
from latte.dataset import Dataset, FrameRef, Sequence, load_calibration
from latte.geometry import Box3D
from latte.labels.classes import class_of
from latte.labels.formats import FORMATS, JSON_FORMAT
from latte.labels.kitti import (
    KittiObject,
    box_to_object,
    dontcare_object,
    format_label_line,
    object_to_box,
    project_box_2d,
    read_label_file,
)
from latte.labels.tracking import TrackedObject, format_tracking_line, read_tracking_file, truncation_level
from latte.provenance import checked
from latte.store import AnnotationStore


class ExchangeError(ValueError):
    """An export or import that cannot be done as asked; the message says why."""


@dataclass
class ExportResult:
    """The files of an export (relative path -> bytes), what was left out and why (``notes``), and
    what was written with a change worth saying (``remarks``: a track id given to a box without one)."""

    files: dict[str, bytes] = field(default_factory=dict)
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


@dataclass
class ImportResult:
    """Frames imported, and frames or lines left alone with the reason."""

    imported: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


def _check_format(fmt: str) -> None:
    if fmt not in FORMATS:
        raise ExchangeError(f"unknown format {fmt!r}; choose one of {', '.join(FORMATS)}")


def _geometry(box: Box3D) -> list[float]:
    return [*box.center, *box.size, box.yaw]


def _image_size(ref: FrameRef, calib: Calibration) -> tuple[int, int]:
    if ref.image is not None:
        try:
            with Image.open(ref.image) as image:
                return image.size
        except OSError:
            pass
    return calib.image_size or KITTI_IMAGE_SIZE


class NotWritten(ValueError):
    """A box that an export cannot write; the message says why and what to do."""


def _number(value, what: str, lo: float = -math.inf, hi: float = math.inf) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not lo <= value <= hi:
        raise ValueError(f"{what} must be a number in [{lo}, {hi}], got {value!r:.40}")
    return float(value)


def kitti_fields(box: BoxAnnotation) -> dict:
    """The box's ``attributes["kitti"]`` (the imported label's human fields), checked; {} without any.

    The attributes are the user's to write: a malformed value raises NotWritten naming
    it, never a crash in the middle of an export.
    """
    kitti = box.attributes.get("kitti")
    if kitti is None:
        return {}
    try:
        if not isinstance(kitti, dict):
            raise ValueError(f"must be an object, got {type(kitti).__name__}")
        out = dict(kitti)
        if "geometry" in kitti:
            if not isinstance(kitti["geometry"], list) or len(kitti["geometry"]) != 7:
                raise ValueError("geometry must be 7 numbers (centre, size, yaw)")
            out["geometry"] = [_number(v, "geometry") for v in kitti["geometry"]]
        if "bbox" in kitti:
            if not isinstance(kitti["bbox"], list) or len(kitti["bbox"]) != 4:
                raise ValueError("bbox must be 4 numbers (left, top, right, bottom)")
            out["bbox"] = [_number(v, "bbox") for v in kitti["bbox"]]
        if "truncated" in kitti:
            out["truncated"] = _number(kitti["truncated"], "truncated", 0.0, 2.0)
        if "occluded" in kitti:
            occluded = kitti["occluded"]
            if isinstance(occluded, bool) or occluded not in (0, 1, 2, 3):
                raise ValueError(f"occluded must be 0, 1, 2 or 3, got {occluded!r:.40}")
        if "alpha" in kitti:
            out["alpha"] = _number(kitti["alpha"], "alpha", -4.0, 4.0)
        if "geometry" in out and not {"bbox", "truncated"} <= set(out):
            raise ValueError("geometry needs its bbox and truncated")
    except ValueError as exc:
        raise NotWritten(f"box {box.id}: attributes.kitti is malformed ({exc}): not written "
                         "(fix or remove attributes.kitti)") from None
    return out


def _human_fields(box: BoxAnnotation) -> dict | None:
    """The imported human-only fields, if the box still is the box they were drawn for."""
    kitti = kitti_fields(box)
    if "geometry" not in kitti or not np.allclose(kitti["geometry"], _geometry(box.box), atol=1e-6):
        return None
    return kitti


def to_kitti_object(box: BoxAnnotation, calib: Calibration, image_size: tuple[int, int]) -> KittiObject:
    """Convert a saved box to a KITTI object; raise :class:`NotWritten` saying why it cannot be written."""
    if box.label is None:
        raise NotWritten(f"box {box.id} has no label: not written (label it, then export again)")
    human = _human_fields(box)
    projected = project_box_2d(box.box, calib, image_size)
    if human is not None:
        bbox, truncated = tuple(human["bbox"]), float(human["truncated"])
    elif projected is None:
        raise NotWritten(f"box {box.id} ({box.label}) is outside the camera's view: "
                         "KITTI object labels cover the image")
    else:
        bbox, truncated = projected
    occluded = int(kitti_fields(box).get("occluded", 0))  # a human's call, kept
    obj = box_to_object(box.box, calib, box.label, bbox=bbox, truncated=truncated, occluded=occluded)
    if human is not None and "alpha" in human:
        # The label's own alpha was computed before its values were rounded to 2 decimals.
        obj = KittiObject(**{**obj.__dict__, "alpha": float(human["alpha"])})
    numbers = [obj.truncated, obj.alpha, *obj.bbox, *obj.dimensions, *obj.location, obj.rotation_y]
    if not all(math.isfinite(v) for v in numbers):  # never a nan or inf in a KITTI file
        raise NotWritten(f"box {box.id} ({box.label}) has no finite KITTI form through this frame's "
                         "calibration: not written")
    return obj


def _saved_frames(store: AnnotationStore, seq: Sequence):
    for ref in seq.frames:
        ann = store.load(seq.id, ref.frame_id)
        if ann.revision > 0:
            yield ref, ann


def _text(lines: list[str]) -> bytes:
    return ("\n".join(lines) + "\n" if lines else "").encode()


def export_sequence(dataset: Dataset, store: AnnotationStore, sequence_id: str, fmt: str,
                    verified_only: bool = False) -> ExportResult:
    """Export a sequence's saved frames in ``fmt``; frames never saved are left out.  Boxes no person
    made or verified (:func:`checked`) are counted in ``unchecked``; ``verified_only`` leaves them out."""
    _check_format(fmt)
    seq = dataset.sequence(sequence_id)
    saved = list(_saved_frames(store, seq))
    result = ExportResult(verified_only=verified_only)
    result.unchecked = sum(1 for _, ann in saved for b in ann.boxes if not checked(b))
    if verified_only:
        saved = [(ref, replace(ann, boxes=tuple(b for b in ann.boxes if checked(b)))) for ref, ann in saved]
    if fmt == "json":
        frames = {ref.frame_id: {"revision": ann.revision, "boxes": [b.to_json() for b in ann.boxes],
                                 "dontcare": [list(r) for r in ann.dontcare]} for ref, ann in saved}
        doc = {"format": JSON_FORMAT, "version": 1, "sequence": seq.id, "frames": frames}
        result.files[f"{seq.id}.json"] = json.dumps(doc, indent=1, allow_nan=False).encode()
        return result
    if fmt == "sustechpoints":  # in the point cloud's own frame: no camera needed
        from latte.labels.sustech import to_object

        for ref, ann in saved:
            objects = [to_object(b) for b in ann.boxes]
            result.files[f"label/{ref.frame_id}.json"] = json.dumps(objects, indent=1, allow_nan=False).encode()
        return result
    tracks = [b.track_id for _, ann in saved for b in ann.boxes if b.track_id is not None]
    next_track = max(tracks, default=-1) + 1
    tracking_lines: list[str] = []
    for ref, ann in saved:
        calib = load_calibration(ref)
        size = _image_size(ref, calib)
        objects: list[tuple[int, KittiObject]] = []  # (track id, object with truncation as tracking writes it)
        for box in ann.boxes:
            try:
                obj = to_kitti_object(box, calib, size)
            except NotWritten as exc:
                result.notes.append(f"{seq.id}/{ref.frame_id}: {exc}")
                continue
            track = box.track_id
            if track is None and fmt == "kitti_tracking":
                track, next_track = next_track, next_track + 1
                result.remarks.append(f"{seq.id}/{ref.frame_id}: box {box.id} has no track id; "
                                      f"written as track {track}")
            if fmt == "kitti_tracking" and "level" not in (_human_fields(box) or {}):
                obj = KittiObject(**{**obj.__dict__, "truncated": float(truncation_level(obj.truncated))})
            objects.append((track, obj))
        objects += [(-1, dontcare_object(region)) for region in ann.dontcare]
        if fmt == "kitti":
            result.files[f"label_2/{ref.frame_id}.txt"] = _text([format_label_line(o) for _, o in objects])
        else:
            number = _frame_number(seq, ref)
            tracking_lines += [format_tracking_line(TrackedObject(number, t, o)) for t, o in objects]
    if fmt == "kitti_tracking":
        result.files[f"label_02/{seq.id}.txt"] = _text(tracking_lines)
    return result


def _frame_number(seq: Sequence, ref: FrameRef) -> int:
    """KITTI tracking numbers frames by their file names where those are numbers."""
    return int(ref.frame_id) if all(f.frame_id.isdigit() for f in seq.frames) else ref.index


def _imported_box(box_id: str, obj: KittiObject, calib: Calibration, track_id: int | None,
                  level: bool = False) -> tuple[BoxAnnotation, str | None]:
    box = object_to_box(obj, calib)
    # Another data set's names go through the keyword table (Argoverse's PEDESTRIAN is a Pedestrian;
    # its ON_ROAD_OBSTACLE, and KITTI's DontCare-like types, are no class).
    label = class_of(obj.type)
    kitti = {"bbox": list(obj.bbox), "truncated": obj.truncated, "occluded": obj.occluded, "alpha": obj.alpha,
             "geometry": _geometry(box)}
    if level:
        kitti["level"] = True  # truncated holds KITTI tracking's integer level
    note = None if label else f"type {obj.type!r} is not a class; box {box_id} imported without a label"
    return BoxAnnotation(id=box_id, box=box, label=label, track_id=track_id, source="imported",
                         attributes={"kitti": kitti}), note


def reference_boxes(ref: FrameRef) -> list[BoxAnnotation]:
    """The frame's own KITTI ``label_2`` objects as boxes (DontCare left out); [] without a label file.

    Ids are ``<frame>-<line>``, as ``latte import`` gives them, so importing twice adds nothing twice.
    """
    if ref.label is None or not ref.label.is_file():
        return []
    if ref.label.suffix == ".json":  # a SUSTechPOINTS scene's own labels
        from latte.labels.sustech import read_label

        return _sustech_boxes(ref.frame_id, read_label(ref.label), False)
    calib = load_calibration(ref)
    return [_imported_box(f"{ref.frame_id}-{k}", obj, calib, None)[0]
            for k, obj in enumerate(read_label_file(ref.label)) if not obj.is_dontcare]


def _import_frame(store: AnnotationStore, seq: Sequence, ref: FrameRef, objects: list[tuple[int | None, KittiObject]],
                  level: bool, force: bool, result: ImportResult) -> None:
    """Import one frame's KITTI objects (with their track ids): boxes, and DontCare as regions."""
    calib = load_calibration(ref)
    boxes, regions = [], []
    for k, (track_id, obj) in enumerate(objects):
        if obj.is_dontcare:
            regions.append(obj.bbox)
            continue
        box, note = _imported_box(f"{ref.frame_id}-{k}", obj, calib, track_id, level=level)
        boxes.append(box)
        if note:
            result.notes.append(f"{seq.id}/{ref.frame_id}: {note}")
    _save_imported(store, seq, ref.frame_id, boxes, regions, force, result)


def _save_imported(store: AnnotationStore, seq: Sequence, frame_id: str, boxes: list[BoxAnnotation],
                   regions: list, force: bool, result: ImportResult) -> None:
    current = store.load(seq.id, frame_id)
    if current.revision > 0 and not force:
        result.notes.append(f"{seq.id}/{frame_id}: has saved work (revision {current.revision}); "
                            "left alone (--force imports over it, keeping it in the history)")
        return
    store.save(seq.id, frame_id, current.revision, boxes, regions)
    result.imported.append(frame_id)


def _numeric_obj_id(obj_id: str) -> bool:
    """A SUSTechPOINTS obj_id that is a track id as it is (a number the page holds exactly)."""
    return obj_id.isdigit() and len(obj_id) < 16


def _sustech_boxes(frame_id: str, objects: list[dict], tracked: bool,
                   track_of: dict[str, int] | None = None) -> list[BoxAnnotation]:
    """SUSTechPOINTS objects as boxes: ids ``<frame>-<k>``, the class from the type
    (:func:`latte.labels.sustech.type_label`), and in a sequence ``obj_id`` as the track id: a number
    as it is, any other id through ``track_of`` (one track id per obj_id of the scene)."""
    from latte.labels.sustech import type_label

    boxes = []
    for k, obj in enumerate(objects):
        label = type_label(obj["obj_type"])
        track = None
        if tracked and obj["obj_id"]:
            track = int(obj["obj_id"]) if _numeric_obj_id(obj["obj_id"]) else (track_of or {}).get(obj["obj_id"])
        kept = {"obj_type": obj["obj_type"], "obj_id": obj["obj_id"], "roll": obj["roll"], "pitch": obj["pitch"],
                "label": label, "track_id": track}
        boxes.append(BoxAnnotation(id=f"{frame_id}-{k}", box=obj["box"], label=label, track_id=track,
                                   source="imported", attributes={"sustech": kept}))
    return boxes


def _import_sustech(store: AnnotationStore, seq: Sequence, source: Path | None, force: bool,
                    result: ImportResult) -> None:
    """SUSTechPOINTS ``label/<frame>.json`` files (``source``: that folder; default the scene's own)."""
    from latte.labels.sustech import SustechError, read_label

    scene = []
    for ref in seq.frames:
        path = source / f"{ref.frame_id}.json" if source is not None else ref.label
        if path is None or not path.is_file() or path.suffix != ".json":
            continue
        try:
            scene.append((ref, read_label(path)))
        except SustechError as exc:
            raise ExchangeError(str(exc)) from None
    # obj_ids that are not numbers ("a7", a UUID) are one track each through the whole scene
    named = sorted({o["obj_id"] for _, objects in scene for o in objects
                    if o["obj_id"] and not _numeric_obj_id(o["obj_id"])})
    track_of = dict(zip(named, store.allocate_track_ids(seq.id, len(named)), strict=True)) \
        if seq.is_sequence and named else {}
    for ref, objects in scene:
        boxes = _sustech_boxes(ref.frame_id, objects, seq.is_sequence, track_of)
        for box, obj in zip(boxes, objects, strict=True):
            if box.label is None:
                result.notes.append(f"{seq.id}/{ref.frame_id}: type {obj['obj_type']!r} is not a class; "
                                    f"box {box.id} imported without a label")
        _save_imported(store, seq, ref.frame_id, boxes, [], force, result)
    if not result.imported and not result.notes:
        raise ExchangeError(f"no SUSTechPOINTS label files for the frames of {seq.id} in "
                            f"{source or 'the scene'}")


def import_sequence(dataset: Dataset, store: AnnotationStore, sequence_id: str, fmt: str,
                    source: Path | None = None, force: bool = False) -> ImportResult:
    """Import labels into a sequence's annotations.

    ``source``: for ``kitti`` a ``label_2`` folder (default: the recording's own
    ``label_2``), for ``kitti_tracking`` a ``label_02/<sequence>.txt`` file, for
    ``json`` an exported file, for ``sustechpoints`` a ``label`` folder (default: the
    scene's own).  Frames with saved work are skipped unless ``force``.
    """
    _check_format(fmt)
    seq = dataset.sequence(sequence_id)
    result = ImportResult()
    if fmt == "kitti":
        for ref in seq.frames:
            path = Path(source) / f"{ref.frame_id}.txt" if source is not None else ref.label
            if path is None or not path.is_file():
                continue
            objects = [(None, obj) for obj in read_label_file(path)]
            _import_frame(store, seq, ref, objects, False, force, result)
        if not result.imported and not result.notes:
            raise ExchangeError(f"no KITTI label files for the frames of {seq.id} in {source or 'the recording'}")
        return result
    if fmt == "sustechpoints":
        _import_sustech(store, seq, Path(source) if source is not None else None, force, result)
        return result
    if source is None:
        raise ExchangeError(f"importing {fmt} needs the file to read")
    if fmt == "kitti_tracking":
        by_number = {_frame_number(seq, ref): ref for ref in seq.frames}
        grouped: dict[int, list[TrackedObject]] = {}
        for item in read_tracking_file(source):
            grouped.setdefault(item.frame, []).append(item)
        for number, items in sorted(grouped.items()):
            ref = by_number.get(number)
            if ref is None:
                result.notes.append(f"frame {number} of {source} is not in {seq.id}: skipped")
                continue
            objects = [(item.track_id, item.object) for item in items]
            _import_frame(store, seq, ref, objects, True, force, result)
        return result
    try:
        doc = json.loads(Path(source).read_text())
    except (OSError, ValueError) as exc:
        raise ExchangeError(f"cannot read {source}: {exc}") from None
    if not isinstance(doc, dict) or doc.get("format") != JSON_FORMAT or not isinstance(doc.get("frames"), dict):
        raise ExchangeError(f"{source} is not a latte annotations export (format {JSON_FORMAT!r})")
    known = set(seq.frame_ids)
    for frame_id, frame in sorted(doc["frames"].items()):
        if frame_id not in known:
            result.notes.append(f"frame {frame_id!r} is not in {seq.id}: skipped")
            continue
        try:
            boxes = parse_boxes(frame.get("boxes"))
            regions = parse_regions(frame.get("dontcare", []))
        except (ValidationError, AttributeError) as exc:
            raise ExchangeError(f"{source}: frame {frame_id}: {exc}") from None
        _save_imported(store, seq, frame_id, boxes, regions, force, result)
    return result
