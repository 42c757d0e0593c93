"""Pre-label whole sequences: run a segmenter over every frame's image, writing ``instances/<frame>.json``.

Each file is written atomically as soon as its frame is done, and frames that already
have one are skipped, so an interrupted run continues where it stopped.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime

from tqdm import tqdm

from latte.dataset import Dataset, load_image
from latte.segmentation.base import Segmenter
from latte.segmentation.coco import write_instances
from latte.segmentation.precomputed import instances_path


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
