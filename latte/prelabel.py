"""Pre-label whole sequences: run a segmenter over every frame's image, writing ``instances/<frame>.json``;
and propose boxes for every frame nobody annotated yet (``latte prelabel --boxes``).

Each file is written atomically as soon as its frame is done, and frames that already
have one are skipped, so an interrupted run continues where it stopped.  Proposals are
saved as a frame's first revision (source "auto", unverified) only where the frame has
no saved revision: saved work is never touched.
"""

from __future__ import annotations

import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime

from tqdm import tqdm

from latte.annotation import BoxAnnotation
from latte.dataset import Dataset, DatasetError, load_image
from latte.frame import read_frame
from latte.fusion.camera import FusionCache, NoImageError
from latte.oneclick import propose
from latte.segmentation.base import Segmenter
from latte.segmentation.coco import write_instances
from latte.segmentation.precomputed import instances_path
from latte.segmentation.sources import SegmentationUnavailable
from latte.store import AnnotationStore, ConflictError


@dataclass
class PrelabelResult:
    written: list[str] = field(default_factory=list)  # frame ids segmented now
    skipped: list[str] = field(default_factory=list)  # frame ids that already had a file
    no_image: list[str] = field(default_factory=list)
    failed: list[tuple[str, str]] = field(default_factory=list)  # (frame id, why)
    instances: int = 0


def prelabel_sequence(dataset: Dataset, sequence_id: str, segmenter: Segmenter, overwrite: bool = False,
                      progress: bool = True, describe: str = "", on_frame: Callable[[str], None] | None = None
                      ) -> PrelabelResult:
    """Segment each frame of a sequence that has an image; see the module docstring."""
    sequence = dataset.sequence(sequence_id)
    result = PrelabelResult()
    bar = tqdm(sequence.frames, desc=sequence_id, unit="frame", disable=not progress)
    for ref in bar:
        path = instances_path(sequence.root, ref.frame_id)
        if ref.image is None or not ref.image.is_file():
            result.no_image.append(ref.frame_id)
            continue
        if path.is_file() and not overwrite:
            result.skipped.append(ref.frame_id)
            continue
        try:
            pixels = load_image(ref.image)
        except OSError as exc:  # PIL's UnidentifiedImageError too
            result.failed.append((ref.frame_id, f"unreadable image {ref.image}: {exc}"))
            continue
        instances = segmenter.segment(pixels)
        info = {"description": f"instance masks of frame {ref.frame_id} by {describe or type(segmenter).__name__}",
                "date_created": datetime.now(UTC).isoformat(timespec="seconds")}
        write_instances(path, instances, (pixels.shape[1], pixels.shape[0]), ref.image.name, info)
        result.written.append(ref.frame_id)
        result.instances += len(instances)
        bar.set_postfix(instances=result.instances)
        if on_frame is not None:
            on_frame(ref.frame_id)
    return result


@dataclass
class ProposeResult:
    written: list[str] = field(default_factory=list)  # frame ids whose proposals were saved now
    saved_before: list[str] = field(default_factory=list)  # frame ids with saved work: left alone
    empty: list[str] = field(default_factory=list)  # frame ids with nothing to propose (tried again next run)
    failed: list[tuple[str, str]] = field(default_factory=list)  # (frame id, why)
    boxes: int = 0
    with_masks: int = 0  # frames whose masks file took part


def _masks_fusion(frame, ref, sequence_root):
    """The frame's fusion from its masks file (the "masks" source, as the server computes it), or None."""
    if not instances_path(sequence_root, ref.frame_id).is_file():
        return None  # no masks file: no image to read either
    try:
        return FusionCache().get(frame, ref, sequence_root, "masks", None, None)
    except (SegmentationUnavailable, NoImageError, ValueError, OSError):  # CalibrationError is a ValueError
        return None


def propose_sequence(dataset: Dataset, store: AnnotationStore, sequence_id: str, progress: bool = True,
                     on_frame: Callable[[str], None] | None = None) -> ProposeResult:
    """Save whole-frame proposals as the first revision of every frame of a sequence without saved work."""
    sequence = dataset.sequence(sequence_id)
    result = ProposeResult()
    bar = tqdm(sequence.frames, desc=f"{sequence_id} boxes", unit="frame", disable=not progress)
    for ref in bar:
        if store.load(sequence.id, ref.frame_id).revision > 0:
            result.saved_before.append(ref.frame_id)
            continue
        try:
            frame = read_frame(ref.velodyne)
        except DatasetError as exc:
            result.failed.append((ref.frame_id, str(exc)))
            continue
        fusion = _masks_fusion(frame, ref, sequence.root)
        result.with_masks += fusion is not None
        proposals = propose(frame.index, fusion)
        if not proposals:
            result.empty.append(ref.frame_id)
            continue
        tracks = store.allocate_track_ids(sequence.id, len(proposals)) if sequence.is_sequence else [None] * len(
            proposals)
        boxes = [BoxAnnotation(id=uuid.uuid4().hex[:12], box=p.box, label=p.label, track_id=t, source="auto",
                               attributes={"score": round(p.score, 3), "proposal": p.source})
                 for p, t in zip(proposals, tracks, strict=True)]
        try:
            store.save(sequence.id, ref.frame_id, 0, boxes)
        except ConflictError:  # someone saved the frame meanwhile: theirs stays
            result.saved_before.append(ref.frame_id)
            continue
        result.written.append(ref.frame_id)
        result.boxes += len(boxes)
        bar.set_postfix(boxes=result.boxes)
        if on_frame is not None:
            on_frame(ref.frame_id)
    return result

