"""What the camera says about a frame: its fusion per mask source (computed once per frame),
the class under a clicked point, and a box's class with the classifier as fallback.

This is the labelling policy the server's routes serialise: masks first (the frame's
masks file, else Mask R-CNN), then the crop classifier when the masks give no class;
"unavailable" only when neither can be had.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from latte.dataset import FrameRef, load_calibration, load_image
from latte.frame import Frame
from latte.fusion.frame_fusion import FrameFusion
from latte.fusion.render import crop
from latte.geometry import Box3D
from latte.labels.classes import keyword_label
from latte.segmentation.sources import ModelSlot, SegmentationUnavailable, resolved_source, segment_frame
from latte.segmentation.weights import CheckpointError, WeightsUnavailable


class NoImageError(LookupError):
    """The frame has no camera image."""


class CameraLabelUnavailable(RuntimeError):
    """Neither masks nor the crop classifier can be had for this frame; the message says why."""


def frame_image(ref: FrameRef) -> np.ndarray:
    """The frame's camera image (H, W, 3) uint8 RGB (its camera's, :meth:`FrameRef.camera`); raises NoImageError."""
    if ref.image is None or not ref.image.is_file():
        which = f" from camera {ref.camera_name}" if ref.camera_name else ""
        raise NoImageError(f"frame {ref.sequence_id}/{ref.frame_id} has no camera image{which}")
    return load_image(ref.image)


def camera_source(ref: FrameRef, sequence_root: Path, source: str) -> str:
    """The mask source a fusion of ``ref``'s camera uses: a masks file (``instances/<frame>.json``)
    is the first camera's, so another camera (``ref.camera_name`` set) has Mask R-CNN only."""
    if ref.camera_name is None:
        return resolved_source(sequence_root, ref.frame_id, source)
    if source == "masks":
        raise SegmentationUnavailable(f"a masks file (instances/{ref.frame_id}.json) is the first camera's; "
                                      f"camera {ref.camera_name} has Mask R-CNN's masks only")
    return "maskrcnn"


@dataclass(eq=False)
class FusionCache:
    """One frame's fusions, one per camera and resolved source ("masks", "maskrcnn"), each computed once.

    A second request for a fusion being computed waits for the first's result.
    """

    fusions: dict[tuple[str | None, str], FrameFusion] = field(default_factory=dict)
    lock: threading.Lock = field(default_factory=threading.Lock)

    def get(self, frame: Frame, ref: FrameRef, sequence_root: Path, source: str, segmenter: ModelSlot | None,
            cache_dir: Path | None, run_model: bool = True) -> FrameFusion:
        """The frame's fusion by ``source`` ("auto", "masks", "maskrcnn") through ``ref``'s camera
        (:meth:`FrameRef.camera`).

        ``run_model`` False: never start Mask R-CNN (a click must stay fast); only a masks
        file or a fusion already computed answers.  Raises SegmentationUnavailable,
        NoImageError or CalibrationError.
        """
        key = (ref.camera_name, camera_source(ref, sequence_root, source))
        fusion = self.fusions.get(key)
        if fusion is not None:
            return fusion
        if key[1] == "maskrcnn" and not run_model:
            raise SegmentationUnavailable("Mask R-CNN has not segmented this frame yet")
        with self.lock:
            fusion = self.fusions.get(key)
            if fusion is None:
                calib = load_calibration(ref)
                image = frame_image(ref)
                if ref.camera_name is not None and cache_dir is not None:
                    cache_dir = cache_dir / "cameras" / ref.camera_name  # a name the index holds, checked safe
                asked = source if ref.camera_name is None else key[1]  # "auto" says why neither source answers
                result = segment_frame(sequence_root, ref.frame_id, image, asked, segmenter, cache_dir)
                fusion = FrameFusion.compute(frame.points, frame.ground, image, calib, result.instances,
                                             result.source)
                self.fusions[key] = fusion
        return fusion


@dataclass(frozen=True)
class ClickedInstance:
    """The camera instance under a click: its class (None when no keyword matches) and ``keep`` (N,)
    the frame points one-click may take: the instance's own (its depth cluster) and those the
    camera does not see (the object goes on outside the image)."""

    label: str | None
    keep: np.ndarray


def clicked_instance(frame: Frame, fusion: FrameFusion | None, point) -> ClickedInstance | None:
    """The camera instance of the frame's point nearest a (3,) click, or None."""
    if fusion is None:
        return None
    _, nearest = frame.index.all_tree.query(np.asarray(point, dtype=np.float64))  # one-click builds it anyway
    k = int(fusion.ids[nearest])
    if k < 0:
        return None
    keep = (np.asarray(fusion.ids) == k) | ~np.asarray(fusion.in_view)
    return ClickedInstance(keyword_label(fusion.instances[k].class_name), keep)


def click_box_label(explicit: str | None, camera: str | None, shape_class: str | None) -> tuple[str | None, str, dict]:
    """A one-clicked box's ``(label, source, attributes)``: the label asked for (source "oneclick"),
    else the camera's (source "fusion"), else the size class its box was fitted with, recorded
    as a proposal to check (``attributes.proposal`` "size"); else no label."""
    if explicit is not None:
        return explicit, "oneclick", {}
    if camera is not None:
        return camera, "fusion", {}
    if shape_class is not None:
        return shape_class, "oneclick", {"proposal": "size"}
    return None, "oneclick", {}


@dataclass(frozen=True)
class CameraLabel:
    """A box's class from the camera: ``label`` (None when nothing matched), its ``score`` and
    ``source`` ("masks", "maskrcnn" or "classifier"), whether the box is in view, its ``crop``
    (H, W, 3 uint8, or None), the mask ``votes``, the classifier's ``top`` classes, and the
    ``unavailable`` sources with their reasons."""

    label: str | None
    score: float
    source: str | None
    in_fov: bool
    crop: np.ndarray | None
    votes: int = 0
    behind: bool = False
    class_name: str | None = None
    top: tuple[tuple[str, float], ...] | None = None
    unavailable: dict[str, str] = field(default_factory=dict)


def camera_label(frame: Frame, ref: FrameRef, box: Box3D, fusion: FrameFusion | None, classifier: ModelSlot,
                 why_no_fusion: str | None = None) -> CameraLabel:
    """Decide a box's class from the camera: the mask vote, else the crop classifier.

    ``fusion`` None (with ``why_no_fusion``): the frame could not be segmented; the crop
    classifier may still answer.  Raises CameraLabelUnavailable when neither source can be
    had, NoImageError without an image.
    """
    reasons = {} if fusion is not None else {"segmentation": why_no_fusion or "no segmentation"}
    if fusion is not None:
        image, calib, vote = fusion.image, fusion.calib, fusion.vote(box, frame.points)
    else:
        image, calib, vote = frame_image(ref), load_calibration(ref), None  # CalibrationError: no calibration
    cut = crop(image, box, calib)
    in_fov = cut is not None and cut.size > 0 and (vote is None or vote.in_fov)
    cut = cut if in_fov else None
    if vote is not None and vote.label is not None:
        return CameraLabel(vote.label, vote.score, fusion.source, in_fov, cut, vote.votes, vote.behind)
    votes = vote.votes if vote else 0
    if not in_fov:
        return CameraLabel(None, 0.0, None, False, None, votes, unavailable=reasons)
    try:
        result = classifier.get().classify(cut)
    except (WeightsUnavailable, CheckpointError) as exc:
        reasons["classifier"] = str(exc)
        if vote is None:
            raise CameraLabelUnavailable("no camera label source for this frame: "
                                         + "; ".join(f"{k}: {v}" for k, v in reasons.items())) from None
        return CameraLabel(None, 0.0, None, True, cut, votes, unavailable=reasons)
    top = tuple((n, p) for n, p in result.top)
    if result.label is None:
        return CameraLabel(None, 0.0, None, True, cut, votes, top=top, unavailable=reasons)
    return CameraLabel(result.label, result.score, "classifier", True, cut, votes, class_name=result.class_name,
                       top=top, unavailable=reasons)
