"""Pre-label whole sequences: run a segmenter over every frame's image, writing ``instances/<frame>.json``;
and propose boxes for every frame nobody annotated yet (``latte prelabel --boxes``).

Each file is written atomically as soon as its frame is done, and frames that already
have one are skipped, so an interrupted run continues where it stopped.  Proposals are
saved as a frame's first revision (source "auto", unverified) only where the frame has
no saved revision: saved work is never touched.
"""

from __future__ import annotations

import dataclasses
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime

from tqdm import tqdm

from latte.annotation import BoxAnnotation
from latte.dataset import Dataset, DatasetError, load_calibration, load_image
from latte.frame import SensorCache
from latte.fusion.camera import NoImageError, frame_image
from latte.fusion.frame_fusion import FrameFusion
from latte.learning.proposals import ProposalLearner
from latte.proposals import propose
from latte.proposals.features import proposal_features
from latte.segmentation.base import Segmenter
from latte.segmentation.coco import write_instances
from latte.segmentation.precomputed import instances_from_document, instances_path, load_instances
from latte.settings import Settings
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


def masks_fusion(frame, ref, sequence_root, document: dict | None = None, image=None):
    """The frame's fusion from its masks file, or from ``document`` (its parsed COCO instances, as a
    Ray worker has them before the driver writes the file): the "masks" source, as the server
    computes it.  ``image``: the frame's (H, W, 3) image where the caller has read it already.
    None where there are no masks, no image or no calibration."""
    path = instances_path(sequence_root, ref.frame_id)
    if document is None and not path.is_file():
        return None  # no masks file: no image to read either
    try:
        image = frame_image(ref) if image is None else image
        size = (image.shape[1], image.shape[0])
        instances = load_instances(path, size) if document is None else instances_from_document(document, size)
        return FrameFusion.compute(frame.points, frame.ground, image, load_calibration(ref), instances, "masks")
    except (NoImageError, ValueError, OSError):  # InstancesFileError and CalibrationError are ValueErrors
        return None


def frame_proposals(frame, fusion, settings: Settings | None = None) -> list[BoxAnnotation]:
    """A frame's whole-frame proposals as unverified "auto" boxes without track ids (``save_proposals``
    gives them theirs), best score first; ``fusion`` is its masks fusion or None."""
    config = (settings or Settings()).proposals
    return [BoxAnnotation(id=uuid.uuid4().hex[:12], box=p.box, label=p.label, source="auto",
                          attributes={"score": round(p.score, 3), "proposal": p.source})
            for p in propose(frame.index, fusion, config)]


def save_proposals(store: AnnotationStore, sequence, frame_id: str, boxes: list[BoxAnnotation]) -> bool:
    """Save ``boxes`` as the frame's first revision, each a new track in a sequence; False (nothing
    written) where someone saved the frame first: theirs stays."""
    if sequence.is_sequence:
        tracks = store.allocate_track_ids(sequence.id, len(boxes))
        boxes = [dataclasses.replace(b, track_id=t) for b, t in zip(boxes, tracks, strict=True)]
    try:
        store.save(sequence.id, frame_id, 0, boxes)
    except ConflictError:
        return False
    return True


def record_proposals(result: ProposeResult, store: AnnotationStore, sequence, frame_id: str,
                     boxes: list[BoxAnnotation], with_masks: bool) -> bool:
    """Save a frame's proposals (``save_proposals``) and count what became of them in ``result``;
    True where they were written."""
    result.with_masks += with_masks
    if not boxes:
        result.empty.append(frame_id)
        return False
    if not save_proposals(store, sequence, frame_id, boxes):
        result.saved_before.append(frame_id)
        return False
    result.written.append(frame_id)
    result.boxes += len(boxes)
    return True


def propose_sequence(dataset: Dataset, store: AnnotationStore, sequence_id: str, progress: bool = True,
                     on_frame: Callable[[str], None] | None = None, settings: Settings | None = None) -> ProposeResult:
    """Save whole-frame proposals as the first revision of every frame of a sequence without saved work,
    with ``settings`` (and the recording's own ``latte.toml`` over them)."""
    sequence = dataset.sequence(sequence_id)
    settings = (settings or Settings()).for_recording(sequence.root)
    result = ProposeResult()
    bar = tqdm(sequence.frames, desc=f"{sequence_id} boxes", unit="frame", disable=not progress)
    sensors = SensorCache()  # the recording's sensor, measured once
    learner = ProposalLearner(store, lambda: [sequence.id])  # what the annotator then keeps teaches it
    for ref in bar:
        if store.load(sequence.id, ref.frame_id).revision > 0:
            result.saved_before.append(ref.frame_id)
            continue
        try:
            frame = sensors.read(ref, settings.ground, settings.oneclick)
        except DatasetError as exc:
            result.failed.append((ref.frame_id, str(exc)))
            continue
        fusion = masks_fusion(frame, ref, sequence.root)
        boxes = frame_proposals(frame, fusion, settings)
        if not record_proposals(result, store, sequence, ref.frame_id, boxes, fusion is not None):
            continue
        learner.remember(sequence.id, ref.frame_id, [(b, proposal_features(
            frame.index, b.box, b.label, b.attributes["score"], b.attributes["proposal"])) for b in boxes], saved=True)
        bar.set_postfix(boxes=result.boxes)
        if on_frame is not None:
            on_frame(ref.frame_id)
    return result

