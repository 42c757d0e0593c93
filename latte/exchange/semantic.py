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

import base64
import io
import zlib
from pathlib import Path

import numpy as np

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


class RecordingLabels:
    """How a recording's frames are labelled on export and import: its settings and label set read once,
    its painted world with its poses (:mod:`latte.world_labels`), each frame's scan read as the server
    reads it."""

    def __init__(self, store: AnnotationStore, seq: Sequence):
        self.seq = seq
        self.settings = Settings().for_recording(seq.root)
        self.labels = self.settings.labels.label_set
        try:
            self.world, self.poses = painted_world(store.root, seq)
        except (ValueError, RuntimeError, ImportError, OSError) as exc:  # odometry failing, a file unreadable
            raise ExchangeError(f"{seq.id}: its painted world's labels cannot be put on its scans: {exc}") from None

    def scan(self, ref):
        return read_scan(ref, self.settings)

    def first_pass_of(self, ref, frame, boxes, painted=None):
        """(semantic, instance) of the frame's points with ``boxes`` and ``painted`` (None: none)."""
        world = world_of_scan(self.world, frame.points, self.poses, ref.frame_id)
        return labels_of(frame.points, frame.ground, boxes, painted, masks_of(self.seq, ref, frame), self.labels, world)


def labels_wire(semantic, instance) -> dict:
    """A frame's point labels in the JSON export: ``{count, encoding: "zlib", semantic, instance}``, each
    base64 of zlib-deflated little-endian uint16 (``numpy.frombuffer(zlib.decompress(base64.b64decode(s)),
    "<u2")``; a KITTI frame labelled by its ground alone takes 3-5 KB, not 600)."""
    def packed(values) -> str:
        return base64.b64encode(zlib.compress(np.asarray(values).astype("<u2").tobytes(), 6)).decode()

    return {"count": len(semantic), "encoding": "zlib", "semantic": packed(semantic), "instance": packed(instance)}


def labels_from_wire(data, count: int, where: str) -> tuple[np.ndarray, np.ndarray]:
    """(semantic, instance) of :func:`labels_wire`'s form (or without ``encoding``: plain base64) for a scan
    of ``count`` points; PointLabelError (naming ``where`` and both counts) where they do not fit."""
    if not isinstance(data, dict) or not {"semantic", "instance"} <= set(data):
        raise PointLabelError(f"{where}: point_labels must be {{count, encoding, semantic, instance}}")
    encoding = data.get("encoding")
    if encoding not in (None, "zlib"):
        raise PointLabelError(f"{where}: unknown point label encoding {encoding!r:.20} (zlib, or none)")
    try:
        raw = [base64.b64decode(data[k], validate=True) for k in ("semantic", "instance")]
        if encoding == "zlib":
            raw = [_inflate(r, 2 * count + 1) for r in raw]
        arrays = [np.frombuffer(r, dtype="<u2") for r in raw]
    except (TypeError, ValueError, zlib.error) as exc:
        raise PointLabelError(f"{where}: point labels are not base64 of little-endian uint16 ({exc})") from None
    if not len(arrays[0]) == len(arrays[1]) == count:
        raise PointLabelError(f"{where} holds {len(arrays[0])} point labels, but the scan has {count} points")
    return arrays[0].astype(np.uint16), arrays[1].astype(np.uint16)


def _inflate(data: bytes, most: int) -> bytes:
    """zlib-inflated ``data``, never more than ``most`` bytes (a small file that inflates to gigabytes is refused)."""
    inflater = zlib.decompressobj()
    out = inflater.decompress(data, most)
    if inflater.unconsumed_tail:
        raise ValueError(f"it inflates to more than {most} bytes")
    return out


def labelled_pcd(points: np.ndarray, semantic: np.ndarray, instance: np.ndarray) -> bytes:
    """A scan as a binary PCD file with its labels: fields x y z intensity (float32), label (the semantic
    id) and instance (uint32), as PCL's PointXYZL reads ``label``."""
    from pypcd4 import PointCloud

    xyzi = np.asarray(points, dtype=np.float32)[:, :4]
    columns = [xyzi[:, 0], xyzi[:, 1], xyzi[:, 2], xyzi[:, 3], np.asarray(semantic, dtype=np.uint32),
               np.asarray(instance, dtype=np.uint32)]
    cloud = PointCloud.from_points(columns, ("x", "y", "z", "intensity", "label", "instance"),
                                   (np.float32, np.float32, np.float32, np.float32, np.uint32, np.uint32))
    buffer = io.BytesIO()
    cloud.save(buffer)
    return buffer.getvalue()


def export_labels(store: AnnotationStore, seq: Sequence, saved, with_scans: bool, files, progress=None,
                  skip=None) -> None:
    """Add each saved frame's ``labels/<frame>.label`` (and ``velodyne/<frame>.bin``) to ``files``, the
    label file last; a frame ``skip(frame, revision)`` answers True for is left out (written before)."""
    recording = RecordingLabels(store, seq)
    for k, (ref, ann) in enumerate(saved):
        if skip is not None and skip(ref.frame_id, ann.revision):
            if progress is not None:
                progress(k + 1, len(saved))
            continue
        frame = recording.scan(ref)
        semantic, instance = recording.first_pass_of(ref, frame, ann.boxes, store.painted(ann))
        if with_scans:
            files[f"velodyne/{ref.frame_id}.bin"] = frame.points[:, :4].astype("<f4").tobytes()
        files[f"labels/{ref.frame_id}.label"] = to_label_file(semantic, instance)
        if progress is not None:
            progress(k + 1, len(saved))


def frames_labelled(store: AnnotationStore, seq: Sequence, saved, notes: list[str]):
    """``(ref, ann, points, semantic, instance)`` of each saved frame whose scan reads (a note for each
    that does not): what the JSON and SUSTechPOINTS exports carry of the point labels."""
    from latte.dataset import DatasetError

    recording = RecordingLabels(store, seq)
    for ref, ann in saved:
        try:
            frame = recording.scan(ref)
        except DatasetError as exc:
            notes.append(f"{seq.id}/{ref.frame_id}: no point labels written: {exc}")
            continue
        yield (ref, ann, frame.points, *recording.first_pass_of(ref, frame, ann.boxes, store.painted(ann)))


def painted_over(recording: RecordingLabels, ref, frame, boxes, semantic, instance) -> PaintedLabels:
    """The painted points that make a frame's labels ``semantic``, ``instance`` over its first pass with ``boxes``;
    PointLabelError where they name ids outside the recording's label set."""
    base_semantic, base_instance = recording.first_pass_of(ref, frame, boxes)
    idx = ((semantic != base_semantic) | (instance != base_instance)).nonzero()[0]
    # The first pass's ids are the set's: where those differ, an id outside it is refused (PointLabelError).
    return PaintedLabels(idx, semantic[idx], instance[idx], known=frozenset(recording.labels.labels))


def import_labels(store: AnnotationStore, seq: Sequence, folder: Path, force: bool, result) -> None:
    """Read ``folder/<frame>.label`` for each frame that has one into its painted labels; a frame with
    painted labels is kept unless ``force``; a file of the wrong length is refused with the counts."""
    folder = Path(folder)
    if not folder.is_dir():
        raise ExchangeError(f"{folder} is no folder of SemanticKITTI .label files")
    recording = RecordingLabels(store, seq)
    for ref in seq.frames:
        path = folder / f"{ref.frame_id}.label"
        if not path.is_file():
            continue
        frame = recording.scan(ref)
        try:
            semantic, instance = from_label_file(path.read_bytes(), len(frame.points), str(path))
        except PointLabelError as exc:
            result.notes.append(f"{ref.frame_id}: {exc}: skipped")
            continue
        current = store.load(seq.id, ref.frame_id)
        if len(store.painted(current)) and not force:
            result.notes.append(f"{ref.frame_id}: has painted point labels already: skipped (--force replaces them)")
            continue
        try:
            painted = painted_over(recording, ref, frame, current.boxes, semantic, instance)
        except PointLabelError as exc:
            result.notes.append(f"{ref.frame_id}: {path}: {exc}: skipped")
            continue
        store.save(seq.id, ref.frame_id, current.revision, list(current.boxes), painted=painted)
        result.imported.append(ref.frame_id)
