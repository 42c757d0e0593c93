"""SemanticKITTI's point labels out and in: ``labels/<frame>.label`` (one little-endian uint32 per
point in the ``.bin``'s order, the semantic id in the low 16 bits, the instance id in the high 16),
and with ``with_scans`` the scans beside them as ``velodyne/<frame>.bin``, the layout of one of its
``sequences/<seq>/`` folders.

A frame's labels on export are its first pass (from its saved boxes, its camera masks file where it has
one, the drive's painted static world (:mod:`latte.world_labels`) and its ground) with its painted points
over it (:mod:`latte.point_labels`).  On import a file's
labels become the frame's painted points where they differ from that first pass, so that export gives
the file back bit for bit.
"""

from __future__ import annotations

from pathlib import Path

from latte.dataset import Sequence
from latte.exchange.common import ExchangeError, read_scan
from latte.point_labels import (
    MaskLabels,
    PaintedLabels,
    PointLabelError,
    from_label_file,
    labels_of,
    to_label_file,
)
from latte.settings import Settings
from latte.store import AnnotationStore
from latte.world_scans import painted_world, world_of_scan


def masks_of(seq: Sequence, ref, frame) -> MaskLabels | None:
    """The frame's camera masks on its points, from its masks file (``instances/<frame>.json``); None
    without one, or without an image or calibration to put it on the points."""
    from latte.calibration import CalibrationError
    from latte.dataset import load_calibration, load_image
    from latte.fusion.frame_fusion import FrameFusion
    from latte.segmentation.sources import SegmentationUnavailable, segment_frame

    if ref.image is None:
        return None
    try:
        image = load_image(ref.image)
        calib = load_calibration(ref)
        found = segment_frame(seq.root, ref.frame_id, image, "masks")
    except (OSError, CalibrationError, SegmentationUnavailable):
        return None
    return MaskLabels.of(FrameFusion.compute(frame.points, frame.ground, image, calib, found.instances, found.source))


def export_labels(store: AnnotationStore, seq: Sequence, saved, with_scans: bool, files, progress=None,
                  skip=None) -> None:
    """Add each saved frame's ``labels/<frame>.label`` (and ``velodyne/<frame>.bin``) to ``files``, the
    label file last; a frame ``skip(frame, revision)`` answers True for is left out (written before)."""
    settings = Settings().for_recording(seq.root)
    labels = settings.labels.label_set
    world, poses = painted_world(store.root, seq)
    for k, (ref, ann) in enumerate(saved):
        if skip is not None and skip(ref.frame_id, ann.revision):
            if progress is not None:
                progress(k + 1, len(saved))
            continue
        frame = read_scan(ref, settings)
        semantic, instance = labels_of(frame.points, frame.ground, ann.boxes, store.painted(ann),
                                       masks_of(seq, ref, frame), labels,
                                       world_of_scan(world, frame.points, ann.boxes, poses, ref.frame_id))
        if with_scans:
            files[f"velodyne/{ref.frame_id}.bin"] = frame.points[:, :4].astype("<f4").tobytes()
        files[f"labels/{ref.frame_id}.label"] = to_label_file(semantic, instance)
        if progress is not None:
            progress(k + 1, len(saved))


def import_labels(store: AnnotationStore, seq: Sequence, folder: Path, force: bool, result) -> None:
    """Read ``folder/<frame>.label`` for each frame that has one into its painted labels; a frame with
    painted labels is kept unless ``force``; a file of the wrong length is refused with the counts."""
    folder = Path(folder)
    settings = Settings().for_recording(seq.root)
    labels = settings.labels.label_set
    if not folder.is_dir():
        raise ExchangeError(f"{folder} is no folder of SemanticKITTI .label files")
    world, poses = painted_world(store.root, seq)
    for ref in seq.frames:
        path = folder / f"{ref.frame_id}.label"
        if not path.is_file():
            continue
        frame = read_scan(ref, settings)
        try:
            semantic, instance = from_label_file(path.read_bytes(), len(frame.points), str(path))
        except PointLabelError as exc:
            result.notes.append(f"{ref.frame_id}: {exc}: skipped")
            continue
        unknown = sorted(set(semantic.tolist()) - set(labels.labels))
        if unknown:
            result.notes.append(f"{ref.frame_id}: {path} has semantic ids {unknown[:5]} the label set does not "
                                "define: skipped")
            continue
        current = store.load(seq.id, ref.frame_id)
        if len(store.painted(current)) and not force:
            result.notes.append(f"{ref.frame_id}: has painted point labels already: skipped (--force replaces them)")
            continue
        base_semantic, base_instance = labels_of(frame.points, frame.ground, current.boxes, None,
                                                 masks_of(seq, ref, frame), labels,
                                                 world_of_scan(world, frame.points, current.boxes, poses, ref.frame_id))
        differ = (semantic != base_semantic) | (instance != base_instance)
        idx = differ.nonzero()[0]
        painted = PaintedLabels(idx, semantic[idx], instance[idx])
        store.save(seq.id, ref.frame_id, current.revision, list(current.boxes), painted=painted)
        result.imported.append(ref.frame_id)
