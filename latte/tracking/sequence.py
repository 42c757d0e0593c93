"""Propagation between two frames of a recording, with the state read from saved annotations."""

from __future__ import annotations

import uuid
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from latte.annotation import BoxAnnotation
from latte.dataset import Dataset, FrameRef
from latte.deleted import at_deleted, deleted_here, recording_memory
from latte.geometry import bev_overlap
from latte.oneclick import FrameIndex
from latte.proposals import Proposal
from latte.store import AnnotationStore, merge_boxes
from latte.tracking.config import TrackingConfig
from latte.tracking.ego import transform_box
from latte.tracking.poses import SequencePoses, ego_poses
from latte.tracking.propagate import PropagationResult, build_track, propagate, registers
from latte.tracking.refit import points_in
from latte.tracking.register import object_points, points_around


def propagate_frames(
    dataset: Dataset, store: AnnotationStore, index_of: Callable[[FrameRef], FrameIndex],
    sequence_id: str, from_frame: str, to_frame: str, config: TrackingConfig | None = None,
    poses: SequencePoses | None = None, track_ids: set[int] | None = None,
    propose: Callable[[FrameRef], list[Proposal]] | None = None,
) -> PropagationResult:
    """Track the saved boxes of ``from_frame`` into ``to_frame``; writes no annotation.

    New boxes get their track id when they are made (one-click, drawing); a saved box of
    ``from_frame`` without one (saved by an older version, or imported) is tracked under
    a new id from the sequence's counter, and the result says so: saving that frame with
    the ids keeps the track the same next time.  ``poses``: the sequence's ``T_world_velo``
    (OXTS or odometry, :mod:`latte.tracking.poses`); without them the drive's OXTS is read
    where it has it, else the ego motion is not compensated (and a note says so).
    A set of unrelated frames (KITTI object frames) propagates nothing: ValueError.
    ``track_ids``: carry only these tracks (the others of ``from_frame`` stay behind).
    ``propose``: the whole-frame proposals of a frame (:func:`latte.proposals.propose`); given, the
    objects that entered ``to_frame`` (proposals scored at least ``config.new_object_score`` that
    no box there covers) are added as new tracks, source "auto", unverified, with
    ``attributes.new`` set.
    """
    config = config or TrackingConfig()
    seq = dataset.sequence(sequence_id)
    if not seq.is_sequence:
        raise ValueError(f"{seq.id} is a set of unrelated frames, not a sequence: nothing is tracked between them")
    src, dst = seq.frame(from_frame), seq.frame(to_frame)
    source = store.load(seq.id, src.frame_id)
    memory = recording_memory(store, seq.id)
    deleted_in_dst = {b.track_id for b in memory.get(dst.frame_id, ()) if b.track_id is not None}
    sequence_poses = poses
    untracked = [b for b in source.boxes if b.track_id is None]
    given = dict(zip((b.id for b in untracked), store.allocate_track_ids(seq.id, len(untracked)), strict=True))
    source_boxes = [replace(b, track_id=given[b.id]) if b.id in given else b for b in source.boxes]
    step = 1 if dst.index >= src.index else -1  # backwards, the filter's time runs the other way
    reach = max(config.history_frames, config.revive_frames)
    refs = [seq.frames[i] for i in range(src.index, src.index - step * reach, -step) if 0 <= i < len(seq.frames)]
    gap = poses.missing([r.frame_id for r in refs + [dst]]) if poses is not None else []
    if poses is not None and not gap:
        poses_by_index = {r.index: poses.poses[r.frame_id] for r in refs + [dst]}
    else:
        poses_by_index = ego_poses(seq, refs + [dst])
    poses_known = poses is not None and not gap
    poses = poses_by_index

    def seen_from_dst(box, ref):
        return box if poses is None else transform_box(box, np.linalg.inv(poses[dst.index]) @ poses[ref.index])

    tracks = {}
    for b in source_boxes:
        if b.track_id is not None and (track_ids is None or b.track_id in track_ids):
            tracks[b.track_id] = (b, [])
    # Tracks of the earlier frames with no box in from_frame (hidden there, or deleted): their
    # latest box, its frame and their history; newest frames first.
    earlier: dict[int, tuple[BoxAnnotation, FrameRef, list]] = {}
    anchors: dict[int, tuple[BoxAnnotation, FrameRef]] = {}  # each track's newest verified box, its frame
    for j, ref in enumerate(refs):
        for b in store.load(seq.id, ref.frame_id).boxes:
            if b.track_id is None or (track_ids is not None and b.track_id not in track_ids):
                continue
            if b.verified:
                anchors.setdefault(b.track_id, (b, ref))
            time = step * ref.index * config.frame_period
            if b.track_id in tracks:
                if j < config.history_frames and not b.attributes.get("predicted"):
                    tracks[b.track_id][1].append((time, seen_from_dst(b.box, ref)))
                continue
            _, _, history = earlier.setdefault(b.track_id, (b, ref, []))
            if not b.attributes.get("predicted") and len(history) < config.history_frames:
                history.append((time, seen_from_dst(b.box, ref)))
    if earlier:  # a track is looked for again where from_frame had no points at its place (it was hidden)
        src_index = index_of(src)
        to_src = np.eye(4) if poses is None else np.linalg.inv(poses[src.index]) @ poses[dst.index]
        for tid, (ann, ref, history) in earlier.items():
            if not history:  # only predictions: the latest one is where it was
                history.append((step * ref.index * config.frame_period, seen_from_dst(ann.box, ref)))
            there = transform_box(build_track(history, config).predict(step * src.index * config.frame_period),
                                  to_src)
            if points_in(src_index, there, config.hidden_margin) < config.hidden_points and not any(
                    b.track_id == tid for b in source.deleted):  # deleted there, not hidden
                tracks[tid] = (ann, history)
    # A track whose only boxes were predictions still starts from its latest one.
    for ann, history in tracks.values():
        if not history:
            history.append((step * src.index * config.frame_period, seen_from_dst(ann.box, src)))
    existing = list(store.load(seq.id, dst.frame_id).boxes)
    dropped = sorted(set(tracks) & deleted_in_dst)  # the annotator deleted their boxes there: they stay deleted
    for tid in dropped:
        del tracks[tid]
    shapes = _shapes(tracks, anchors, {b.id for b in source_boxes}, src, index_of,
                     lambda ref: np.eye(4) if poses is None else np.linalg.inv(poses[dst.index]) @ poses[ref.index],
                     config)
    verified = {tid: ann if ann.verified else anchors[tid][0] for tid, (ann, _) in tracks.items()
                if ann.verified or (ann.source == "tracked" and tid in anchors)}
    result = propagate(tracks, step * dst.index * config.frame_period, index_of(dst), existing, config,
                       world=poses_by_index is not None, shapes=shapes, verified=verified)
    result.source_track_ids = given
    result.base = existing
    if dropped:
        result.notes.append(f"track(s) {', '.join(map(str, dropped))} were deleted in {dst.frame_id}: "
                            "not carried there")
    if propose is not None:
        deleted = deleted_at(store, seq, dst.frame_id, sequence_poses)
        _add_newcomers(result, propose(dst), store, seq.id, config, deleted)
    for box_id, track_id in given.items():
        result.notes.append(f"box {box_id} of {src.frame_id} had no track id: tracked as {track_id}")
    if gap and poses is None:
        result.notes.append(f"frame(s) {', '.join(gap[:3])} have no pose (their scans could not be read): "
                            "the ego motion is not compensated here")
    elif poses is None and not poses_known:
        result.notes.append("no poses for these frames yet (no OXTS; odometry not computed): the ego motion "
                            "is not compensated")
    return result


def _shapes(tracks, anchors: dict[int, tuple[BoxAnnotation, FrameRef]], source_ids: set[str], src: FrameRef,
            index_of: Callable[[FrameRef], FrameIndex], to_dst: Callable[[FrameRef], np.ndarray],
            config: TrackingConfig) -> dict[int, tuple]:
    """What each track is followed by (see :func:`latte.tracking.propagate.propagate`): a box, the
    points it holds in its frame and those beside it there, all moved to the target frame
    (``to_dst(frame)``: 4 x 4).  The
    track's newest verified box (``anchors``) where its box in ``src`` is only tracked from it: its
    points, registered afresh each frame, keep the annotator's placement with no drift piling up
    frame on frame; else its box in ``src`` (``source_ids``), re-found there (not predicted)."""
    out = {}
    for tid, (ann, _) in tracks.items():
        if ann.id not in source_ids or ann.attributes.get("predicted") and tid not in anchors \
                or not registers(ann.box, config):
            continue
        box, ref = ann, src
        if not ann.verified and ann.source == "tracked" and tid in anchors:
            box, ref = anchors[tid]
        index = index_of(ref)
        xyz = object_points(index, box.box, config.register)
        around = points_around(index, box.box, config.register)
        move = to_dst(ref)
        out[tid] = (transform_box(box.box, move), xyz @ move[:3, :3].T + move[:3, 3],
                    around @ move[:3, :3].T + move[:3, 3])
    return out


def deleted_at(store: AnnotationStore, seq, frame_id: str, poses: SequencePoses | None = None
               ) -> list[BoxAnnotation]:
    """The boxes deleted at ``frame_id`` of the recording ``seq``, in that frame's coordinates
    (:func:`latte.deleted.deleted_here`): its own, and in a sequence those of its other frames moved
    through ``poses`` (else its OXTS) where they are known."""
    memory = recording_memory(store, seq.id)
    if not memory:
        return []
    world = _world_poses(seq, sorted(set(memory) | {frame_id}), poses) if seq.is_sequence else None
    return deleted_here(memory, frame_id, world)


def _world_poses(seq, frame_ids: list[str], poses: SequencePoses | None) -> dict[str, np.ndarray] | None:
    """``T_world_velo`` of ``frame_ids``: the sequence's ``poses`` where they have them all, else its OXTS;
    None where neither knows them."""
    if poses is not None and not poses.missing(frame_ids):
        return {f: poses.poses[f] for f in frame_ids}
    refs = [seq.frame(f) for f in frame_ids]
    by_index = ego_poses(seq, refs)
    return None if by_index is None else {r.frame_id: by_index[r.index] for r in refs}


def _add_newcomers(result: PropagationResult, proposals: list[Proposal], store: AnnotationStore,
                   sequence_id: str, config: TrackingConfig, deleted: list[BoxAnnotation]) -> None:
    """Add the proposals of objects no box of ``result`` covers (best score first), each a new track;
    none where the annotator deleted a box (``deleted``, in this frame's coordinates)."""
    fresh = []
    refused = 0
    for p in proposals:
        if p.score < config.new_object_score or p.points < config.new_object_points:
            continue
        if at_deleted(p.box, deleted) is not None:
            refused += 1
            continue
        boxes = [b.box for b in result.boxes] + fresh
        if any(bev_overlap(b, p.box) > config.new_object_overlap
               or np.hypot(b.center[0] - p.box.center[0], b.center[1] - p.box.center[1]) < config.new_object_distance
               for b in boxes):
            continue
        fresh.append(p.box)
        [track] = store.allocate_track_ids(sequence_id)
        result.boxes.append(BoxAnnotation(
            id=f"n{track}-{uuid.uuid4().hex[:8]}", box=p.box, label=p.label, track_id=track, source="auto",
            verified=False, attributes={"new": True, "score": round(p.score, 3), "proposal": p.source}))
    if fresh:
        result.notes.append(f"{len(fresh)} new object(s) proposed where no track was")
    if refused:
        result.notes.append(f"{refused} proposal(s) left out: a box was deleted there")


@dataclass
class ThroughResult:
    """What tracking through frames wrote: the frames saved (in order), where each lost track was
    lost (track id -> its last frame with a box: the frame whose box is only its prediction, or for
    a track hidden until it was given up, the frame of its last box, where the review grid shows it
    end), and notes."""

    frames: list[str] = field(default_factory=list)
    lost: dict[int, str] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    unchanged: list[str] = field(default_factory=list)  # frames reached that it left as they were


class NothingToTrack(ValueError):
    """The frame holds no track to carry (no boxes, or none of the tracks asked for)."""


def check_something_to_track(store: AnnotationStore, sequence_id: str, frame_id: str,
                             track_ids: set[int] | None = None) -> None:
    """Raise :class:`NothingToTrack` where the frame has no boxes, or none of the tracks ``track_ids``."""
    held = store.load(sequence_id, frame_id).boxes
    if not held:
        raise NothingToTrack(f"{sequence_id}/{frame_id} has no boxes: nothing to track")
    if track_ids is not None and not {b.track_id for b in held} & set(track_ids):
        raise NothingToTrack(f"{sequence_id}/{frame_id} holds none of the tracks {sorted(track_ids)[:10]}")


def keep_given_track_ids(store: AnnotationStore, sequence_id: str, frame_id: str, given: dict[str, int],
                         user: str | None = None) -> None:
    """Save the track ids propagation gave a frame's boxes that had none, into what the frame holds now
    (a box deleted or given an id meanwhile is left as it is)."""
    if given:
        store.update(sequence_id, frame_id, lambda current: [
            replace(b, track_id=given[b.id]) if b.id in given and b.track_id is None else b for b in current.boxes],
            user=user)


def save_propagated(store: AnnotationStore, sequence_id: str, frame_id: str, result: PropagationResult,
                    user: str | None = None) -> bool:
    """Save a propagation's boxes into their frame as any client saves: where someone saved the frame
    after the propagation read it, their boxes are merged in (:func:`latte.store.merge_boxes`: what they
    added, changed or deleted stays so).  Nothing is written where nothing changes; True when written."""
    def change(current):
        if [b.to_json() for b in current.boxes] == [b.to_json() for b in result.base]:
            return result.boxes
        return merge_boxes(result.base, result.boxes, list(current.boxes))

    return store.update(sequence_id, frame_id, change, user=user) is not None


def track_through(
    dataset: Dataset, store: AnnotationStore, index_of: Callable[[FrameRef], FrameIndex], sequence_id: str,
    from_frame: str, count: int, step: int = 1, track_ids: set[int] | None = None,
    poses: SequencePoses | None = None, progress: Callable[[int, int], None] | None = None,
    user: str | None = None, cancelled: Callable[[], bool] | None = None, config: TrackingConfig | None = None,
) -> ThroughResult:
    """Carry the tracks of ``from_frame`` (all, or ``track_ids``) through the next ``count`` frames
    (``step`` -1: the previous ones), saving each frame as a new revision as it goes, under ``user``,
    merged into whatever was saved there meanwhile (:func:`save_propagated`); a frame it would not
    change is not written.  Raises :class:`NothingToTrack` when ``from_frame`` has no track to carry
    (nothing is written).  ``cancelled``: asked before each frame; True stops the run there.

    Each frame keeps its own boxes (a box there continues its track); a track that is not
    re-found keeps its predicted box in that frame, is reported in ``lost`` and carried no
    further.  A hidden track (no points where predicted) gets no box and is looked for in the
    next frames while its last box is within the tracker's history; then it is lost where it
    was last looked for.  Stops at the sequence's end or when no track is left.
    """
    if step not in (1, -1) or count < 1:
        raise ValueError(f"step must be 1 or -1 and count at least 1, got {step} and {count}")
    seq = dataset.sequence(sequence_id)
    current = seq.frame(from_frame)
    check_something_to_track(store, seq.id, current.frame_id, track_ids)
    out = ThroughResult()
    alive = set(track_ids) if track_ids is not None else None
    unseen: dict[int, int] = {}  # frames in a row a track has been hidden
    last_box: dict[int, str] = {}  # track id -> the newest frame holding a box of it
    config = config or TrackingConfig()
    history = config.history_frames
    for k in range(count):
        i = current.index + step
        if not 0 <= i < len(seq.frames):
            out.notes.append(f"stopped at {current.frame_id}: the sequence ends there")
            break
        target = seq.frames[i]
        if cancelled is not None and cancelled():
            out.notes.append(f"cancelled before {target.frame_id}")
            break
        result = propagate_frames(dataset, store, index_of, seq.id, current.frame_id, target.frame_id,
                                  config=config, poses=poses, track_ids=alive)
        # the source's boxes without a track id keep the ids they were given
        keep_given_track_ids(store, seq.id, current.frame_id, result.source_track_ids, user)
        if alive is None:  # every track of the first frame, with the ids its untracked boxes were given
            alive = {b.track_id for b in store.load(seq.id, current.frame_id).boxes if b.track_id is not None}
        lost = {b.track_id for b in result.boxes if b.attributes.get("predicted") and b.track_id in alive}
        for tid in alive:  # hidden (no points where predicted): looked for again while its last box is in reach
            last_box.setdefault(tid, current.frame_id)
            unseen[tid] = unseen.get(tid, 0) + 1 if tid in result.hidden else 0
            if tid not in result.hidden:
                last_box[tid] = target.frame_id
            if unseen[tid] >= history - 1:
                lost.add(tid)
        for tid in lost:
            out.lost[tid] = last_box.get(tid, target.frame_id)
        alive -= lost
        if save_propagated(store, seq.id, target.frame_id, result, user):
            out.frames.append(target.frame_id)
        else:
            out.unchanged.append(target.frame_id)
        if progress is not None:
            progress(k + 1, count)
        if not alive:
            out.notes.append(f"stopped at {target.frame_id}: no track left to carry")
            break
        current = target
    return out
