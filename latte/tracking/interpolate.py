"""Keyframe interpolation: fill the frames between a track's boxes, then re-fit each on its points.

For a track with boxes in two or more frames (its keyframes: boxes an annotator made or
verified, never interpolated or predicted ones), every frame between two keyframes gets a
box: the centre follows the track's motion in the world frame (a cubic Hermite curve whose
tangents run along the keyframes' headings, so a turning car is followed round its turn,
not cut across), the yaw turns the shorter way, the size is the keyframes' own (the
verified ones' where there are), and the box is then re-fitted on that frame's points
keeping the size.  Nothing is saved here; boxes are ``source: "interpolated"``, unverified.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from latte.annotation import BoxAnnotation
from latte.dataset import Dataset, FrameRef
from latte.geometry import Box3D, wrap_angle
from latte.oneclick import FrameIndex
from latte.store import AnnotationStore
from latte.tracking.config import TrackingConfig
from latte.tracking.ego import transform_box
from latte.tracking.kalman import align_yaw
from latte.tracking.poses import SequencePoses
from latte.tracking.refit import refit

NOT_KEYFRAMES = ("interpolated", "tracked", "auto")  # machine-made boxes are not keyframes unless verified


@dataclass
class Interpolation:
    """The boxes made (frame id -> box, each in its frame's LiDAR frame), the keyframes used,
    and the frames whose box stayed where the curve put it (no points to re-fit on)."""

    boxes: dict[str, BoxAnnotation]
    keyframes: list[str]
    not_refitted: list[str]


def keyframes(store: AnnotationStore, seq, track_id: int) -> list[tuple[FrameRef, BoxAnnotation]]:
    """The track's keyframe boxes in frame order: verified, or made by hand or by one-click."""
    out = []
    for ref in seq.frames:
        for box in store.load(seq.id, ref.frame_id).boxes:
            if box.track_id == track_id and (box.verified or box.source not in NOT_KEYFRAMES) \
                    and not box.attributes.get("predicted"):
                out.append((ref, box))
                break
    return out


def _hermite(p0: np.ndarray, p1: np.ndarray, t0: np.ndarray, t1: np.ndarray, s: float) -> np.ndarray:
    h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
    h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
    return h00 * p0 + h10 * t0 + h01 * p1 + h11 * t1


def _tangent(yaw: float, chord: np.ndarray) -> np.ndarray:
    """The heading's direction (either way: a box's front and back look alike) along the chord, as long."""
    d = np.array([math.cos(yaw), math.sin(yaw)])
    length = float(np.linalg.norm(chord))
    return d * length * (1.0 if float(d @ chord) >= 0 else -1.0)


def between(a: Box3D, b: Box3D, s: float) -> Box3D:
    """The box a fraction ``s`` in [0, 1] of the way from ``a`` to ``b`` (both in one frame)."""
    pa, pb = np.asarray(a.center), np.asarray(b.center)
    chord = pb[:2] - pa[:2]
    xy = _hermite(pa[:2], pb[:2], _tangent(a.yaw, chord), _tangent(b.yaw, chord), s)
    z = pa[2] + s * (pb[2] - pa[2])
    yaw_b = align_yaw(b.yaw, a.yaw)  # the shorter way round (a box is symmetric)
    size = tuple(float(u + s * (v - u)) for u, v in zip(a.size, b.size, strict=True))
    return Box3D((float(xy[0]), float(xy[1]), float(z)), size, wrap_angle(a.yaw + s * (yaw_b - a.yaw)))


def interpolate_track(
    dataset: Dataset, store: AnnotationStore, index_of: Callable[[FrameRef], FrameIndex], sequence_id: str,
    track_id: int, poses: SequencePoses | None, config: TrackingConfig | None = None,
) -> Interpolation:
    """Boxes for the frames between the track's keyframes (see the module's description).

    ``poses``: the sequence's ``T_world_velo`` (OXTS or odometry); without them the
    sensor is taken to stand still.  ValueError for a frame set or fewer than two keyframes.
    """
    import uuid

    config = config or TrackingConfig()
    seq = dataset.sequence(sequence_id)
    if not seq.is_sequence:
        raise ValueError(f"{seq.id} is a set of unrelated frames, not a sequence: nothing lies between them")
    keys = keyframes(store, seq, track_id)
    if len(keys) < 2:
        raise ValueError(f"track {track_id} has {len(keys)} keyframe box(es) in {seq.id}; interpolation needs two "
                         "(a keyframe box is one made or verified by hand and saved: V verifies a box)")

    def world(ref: FrameRef) -> np.ndarray:
        if poses is None:
            return np.eye(4)
        if ref.frame_id not in poses.poses:
            raise ValueError(f"frame {ref.frame_id} has no pose ({poses.gaps.get(ref.frame_id, 'unknown')}): "
                             "interpolation through it cannot follow the ego motion")
        return poses.poses[ref.frame_id]

    verified = [b for _, b in keys if b.verified]
    size = tuple(float(v) for v in np.mean([b.box.size for b in (verified or [b for _, b in keys])], axis=0))
    out: dict[str, BoxAnnotation] = {}
    not_refitted: list[str] = []
    for (ra, ba), (rb, bb) in zip(keys, keys[1:], strict=False):
        a = transform_box(Box3D(ba.box.center, size, ba.box.yaw), world(ra))
        b = transform_box(Box3D(bb.box.center, size, bb.box.yaw), world(rb))
        for i in range(ra.index + 1, rb.index):
            ref = seq.frames[i]
            s = (i - ra.index) / (rb.index - ra.index)
            guess = transform_box(between(a, b, s), np.linalg.inv(world(ref)))
            fitted = refit(index_of(ref), guess, ba.label, config)
            box = guess if fitted is None else Box3D(fitted.center, size, fitted.yaw)
            if fitted is None:
                not_refitted.append(ref.frame_id)
            out[ref.frame_id] = BoxAnnotation(f"i{track_id}-{uuid.uuid4().hex[:8]}", box, ba.label,
                                              track_id=track_id, source="interpolated", verified=False)
    return Interpolation(out, [r.frame_id for r, _ in keys], not_refitted)


def save_interpolation(store: AnnotationStore, sequence_id: str, result: Interpolation,
                       user: str | None = None) -> list[str]:
    """Write the boxes into their frames as new revisions, into what each frame holds at the moment
    of writing (a save made meanwhile is kept); a verified box of the track is never replaced (that
    frame is skipped), an unverified one is.  Returns the frames written."""
    written = []
    for frame_id, box in result.boxes.items():
        def change(current, box=box):
            if any(b.verified for b in current.boxes if b.track_id == box.track_id):
                return None
            return [b for b in current.boxes if b.track_id != box.track_id] + [box]

        if store.update(sequence_id, frame_id, change, user=user) is not None:
            written.append(frame_id)
    return written

