"""Import existing labels as a start (KITTI object or tracking, JSON, SUSTechPOINTS), and read a
frame's reference labels."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from latte.annotation import BoxAnnotation, ValidationError, parse_boxes, parse_regions
from latte.calibration import Calibration
from latte.dataset import Dataset, DatasetError, FrameRef, Sequence, load_calibration
from latte.exchange.common import ExchangeError, check_format, frame_number, geometry_of
from latte.labels.classes import class_of
from latte.labels.formats import JSON_FORMAT
from latte.labels.kitti import (
    KittiObject,
    object_to_box,
    read_label_file,
)
from latte.labels.tracking import TrackedObject, read_tracking_file
from latte.point_labels import PointLabelError
from latte.store import AnnotationStore
from latte.world import WorldError


@dataclass
class ImportResult:
    """Frames imported, and frames or lines left alone with the reason."""

    imported: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


def _imported_box(box_id: str, obj: KittiObject, calib: Calibration, track_id: int | None,
                  level: bool = False) -> tuple[BoxAnnotation, str | None]:
    box = object_to_box(obj, calib)
    # Another data set's names go through the keyword table (Argoverse's PEDESTRIAN is a Pedestrian;
    # its ON_ROAD_OBSTACLE, and KITTI's DontCare-like types, are no class).
    label = class_of(obj.type)
    kitti = {"bbox": list(obj.bbox), "truncated": obj.truncated, "occluded": obj.occluded, "alpha": obj.alpha,
             "geometry": geometry_of(box)}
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
                   regions: list, force: bool, result: ImportResult, point_labels=None, recording=None) -> None:
    current = store.load(seq.id, frame_id)
    if current.revision > 0 and not force:
        result.notes.append(f"{seq.id}/{frame_id}: has saved work (revision {current.revision}); "
                            "left alone (--force imports over it, keeping it in the history)")
        return
    painted = None
    if point_labels is not None:  # a JSON export's: painted where they differ from the boxes' first pass
        from latte.exchange.semantic import labels_from_wire, painted_over

        ref = seq.frame(frame_id)
        try:
            frame = recording.scan(ref)
            semantic, instance = labels_from_wire(point_labels, len(frame.points), f"{seq.id}/{frame_id}")
            painted = painted_over(recording, ref, frame, boxes, semantic, instance)
        except (PointLabelError, DatasetError, WorldError) as exc:
            result.notes.append(f"{seq.id}/{frame_id}: its point labels were not imported: {exc}")
    store.save(seq.id, frame_id, current.revision, boxes, regions, painted=painted)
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
                                   source="imported", attributes={"sustech": kept, **obj.get("attributes", {})}))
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
    scene's own), for ``semantickitti`` a folder of ``<frame>.label`` files (default: the
    recording's own ``labels/``).  Frames with saved work are skipped unless ``force``.
    """
    check_format(fmt)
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
    if fmt == "semantickitti":
        from latte.exchange.semantic import import_labels

        import_labels(store, seq, Path(source) if source is not None else seq.root / "labels", force, result)
        if not result.imported and not result.notes:
            raise ExchangeError(f"no SemanticKITTI .label files for the frames of {seq.id} in "
                                f"{source or seq.root / 'labels'}")
        return result
    if source is None:
        raise ExchangeError(f"importing {fmt} needs the file to read")
    if fmt == "kitti_tracking":
        by_number = {frame_number(seq, ref): ref for ref in seq.frames}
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
    recording = None  # how the frames' point labels are read: once, before anything is saved
    if any(isinstance(f, dict) and "point_labels" in f for f in doc["frames"].values()):
        from latte.exchange.semantic import RecordingLabels

        recording = RecordingLabels(store, seq)
    for frame_id, frame in sorted(doc["frames"].items()):
        if frame_id not in known:
            result.notes.append(f"frame {frame_id!r} is not in {seq.id}: skipped")
            continue
        try:
            boxes = parse_boxes(frame.get("boxes"))
            regions = parse_regions(frame.get("dontcare", []))
        except (ValidationError, AttributeError) as exc:
            raise ExchangeError(f"{source}: frame {frame_id}: {exc}") from None
        _save_imported(store, seq, frame_id, boxes, regions, force, result, frame.get("point_labels"), recording)
    return result
