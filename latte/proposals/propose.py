"""Whole-frame proposals: a box for every object the frame shows, with a class and a score.

Camera instances propose first where a frame has masks: each instance's points (its
depth cluster, as fusion gave them) are fitted with that class's prior.  The points no
mask took are grouped into objects by connected cells of a bird's-eye grid (0.25 m:
neighbouring cars a door's width apart stay apart), fitted like a one-click cluster,
and kept when their shape is one of the classes': walls, hedges, poles and kerbs are
not.  Nothing is saved; every proposal is unverified.
"""

from __future__ import annotations

import numpy as np

from latte.geometry import Box3D, bev_iou
from latte.oneclick.backdrop import before_backdrop
from latte.oneclick.boxfit import stood_on_ground
from latte.oneclick.config import NoObjectError
from latte.oneclick.heading import traffic_heading
from latte.oneclick.index import FrameIndex
from latte.oneclick.policy import VEHICLE_CLASSES, fit_on_index, one_click
from latte.oneclick.shape import reaches_top_beam
from latte.proposals.config import DEFAULT_PROPOSALS, Proposal, ProposalConfig
from latte.proposals.grouping import grid_groups, joined
from latte.proposals.learned import load_scorer
from latte.proposals.scoring import free_space, shape_class, shape_score, smoothness


def _fit(index: FrameIndex, positions: np.ndarray, label: str | None,
         traffic: float | None = None) -> tuple[Box3D, str | None]:
    return fit_on_index(index, index.object_xyz[positions], index.config, label, traffic)


def well_seen(proposals, index: FrameIndex, config: ProposalConfig = DEFAULT_PROPOSALS) -> list[Box3D]:
    """The boxes of the vehicle ``proposals`` sure enough (``known_score``) and seen with enough points
    (one-click's ``heading_prior_points``) to tell sparse clusters the way the traffic runs."""
    return [p.box for p in proposals if p.label in VEHICLE_CLASSES and p.score >= config.known_score
            and p.points >= index.config.heading_prior_points]



def propose(index: FrameIndex, fusion=None, config: ProposalConfig = DEFAULT_PROPOSALS) -> list[Proposal]:
    """Propose a box for every object of a frame.

    ``index``: the frame's one-click index (its config's priors and fitting).  ``fusion``: the
    frame's camera fusion where it has masks (``latte.fusion.frame_fusion.FrameFusion``: ``instances``,
    each frame point's instance ``ids`` (N,) and ``in_view`` (N,)); then the camera has the say in
    its view (groups of points it sees but no mask took are not proposed) and shape alone
    proposes outside it.  Shape proposals are scored by the rules and, where ``config.learned_score``,
    by what labelled real frames taught (:mod:`latte.proposals.learned`).  Returns proposals, best
    score first.
    """
    from latte.labels.classes import keyword_label

    config = config.for_sensor(index.sensor)
    priors = index.config.size_priors
    xyz = index.object_xyz
    n = len(xyz)
    if n == 0:
        return []
    in_range = np.hypot(xyz[:, 0], xyz[:, 1]) <= config.max_range
    height = xyz[:, 2] - index.ground_model.ground_z(xyz[:, :2])
    usable = np.flatnonzero(in_range & (height >= config.min_height) & (height <= config.max_height))
    groups = joined(xyz[usable, :2], grid_groups(xyz[usable, :2], config.cell), config)  # (len(usable),)
    count = int(groups.max()) + 1 if len(groups) else 0
    out: list[Proposal] = []
    has_instance = np.zeros(count, dtype=bool)
    camera = fusion is not None
    if camera:
        ids = np.asarray(fusion.ids)[index.object_indices][usable]
        seen = np.asarray(fusion.in_view)[index.object_indices][usable]
        for k, inst in enumerate(fusion.instances):
            label = keyword_label(inst.class_name)
            mine = ids == k
            has_instance[np.unique(groups[mine])] = True
            if label not in priors or inst.score < config.min_mask_score or mine.sum() < config.min_mask_points:
                continue
            # The instance's object goes on where the camera cannot see: its groups' unseen points.
            # A mask's edge misses some of the object's points the camera does see (the mask is a
            # little smaller than the object, the calibration a little off): a group no other
            # instance takes, no longer than the class can be, gives them back.
            own = np.unique(groups[mine])
            members = mine | (np.isin(groups, own) & ~seen & (ids < 0))
            others = np.unique(groups[(ids >= 0) & (ids != k)])
            alone = np.isin(groups, np.setdiff1d(own, others)) & (ids < 0)
            if alone.any() and np.ptp(xyz[usable[mine | alone], :2], axis=0).max() \
                    <= priors[label][0] * config.max_length_ratio:
                members |= alone
            box, shape = _fit(index, usable[members], None)  # the camera's "car" is a van too: the points say
            if not (label in VEHICLE_CLASSES and shape in VEHICLE_CLASSES):
                box, _ = _fit(index, usable[members], label)
            else:
                label = shape
            over = np.subtract(box.size[:2], priors[label][:2]) > index.config.merge_margin  # length, width
            if _longer_than_class(box, priors[label], config) or (label in VEHICLE_CLASSES and (
                    over[1] or (over[0] and label not in index.config.keeps_length))):
                # Longer than the class can be (a wall just behind the object came through the mask's
                # edge, their depths too near to part), or a car or van longer than its prior by
                # one-click's merge margin (the car parked behind it joined; a truck's length is its
                # own, see OneClickConfig.keeps_length), or any vehicle as much
                # wider (a few points of the car behind a truck, as far as its far end): one-click on
                # the instance's points repairs the merge as for a click (the prior-sized footprint in
                # free space).
                keep = np.zeros(len(index.points), dtype=bool)
                keep[index.object_indices[usable[members]]] = True
                seen_xyz = xyz[usable[mine]]
                click = seen_xyz[np.argmin(np.linalg.norm(seen_xyz - np.median(seen_xyz, axis=0), axis=1))]
                try:
                    repaired = one_click(index, click, label=label, keep=keep)
                except NoObjectError:
                    continue
                box, members = repaired.box, np.isin(index.object_indices[usable], repaired.point_indices)
            confidence = min(1.0, int(mine.sum()) / config.full_points)
            out.append(Proposal(box, label, float(inst.score) * (0.5 + 0.5 * confidence), "masks",
                                int(members.sum())))
    shaped: list[tuple[Proposal, np.ndarray]] = []  # shape proposals and their points, kept below
    order = np.argsort(groups, kind="stable")
    bounds = np.searchsorted(groups[order], np.arange(count + 1))

    def shape_proposal(members: np.ndarray, known: list[Box3D]) -> tuple[Proposal, np.ndarray] | None:
        """The shape proposal of a group (positions in ``usable``), or None; a sparse group's heading
        runs the way the ``known`` vehicles around it do, where they agree."""
        if camera and seen[members].mean() >= 0.5:
            return None  # the camera sees it and found no object there
        positions = usable[members]
        if np.ptp(xyz[positions, :2], axis=0).max() > config.max_extent:
            return None
        fitted = _classed(index, positions, config, known)
        if fitted is None or fitted[1] == "Truck":
            # No class's shape, longer than its class can be (a wall or a hedge row as high as a
            # car), or a truck's: or an object and the fence just behind it, which the grid joined.
            front = _before_backdrop(index, positions, config)
            split = _classed(index, front, config, known) if front is not None else None
            if split is not None:
                fitted, positions = split, front
        if fitted is None:
            return None
        box, label = fitted
        if any(bev_iou(box, p.box) > config.overlap_iou for p in out):
            return None  # the camera's object
        confidence = min(1.0, len(positions) / config.full_points)
        # A truck's body is as varied as its load (a tanker's round tank keeps its points off the
        # box's faces): there a surface as smooth as a vehicle's panels counts as solid too (and
        # its smoothness then counts twice, as solid and as smooth).
        smooth_solid = label in config.smooth_is_solid
        smooth = smoothness(xyz[positions], config) if smooth_solid else 1.0
        hidden = stood_on_ground(xyz[positions], box, index.config)  # its lower part hidden by something nearer
        if not hidden and box.bottom_z - index.ground_under(np.asarray(box.center[:2])) > config.max_float:
            return None  # hangs over the ground: no object
        score = shape_score(box, xyz[positions], label, priors, config, smooth if smooth_solid else 0.0, hidden) \
            * (config.sparse_floor + (1 - config.sparse_floor) * confidence) \
            * free_space(index, box, xyz[positions], config) \
            * (config.small_shape if label in config.people else 1.0)
        if score > 0:
            score *= smooth if smooth_solid else smoothness(xyz[positions], config)
        return Proposal(box, label, score, "shape", len(positions)), xyz[positions]

    candidates = [order[bounds[g]:bounds[g + 1]] for g in range(count) if not has_instance[g]]
    candidates = [m for m in candidates if len(m) >= config.min_points]
    dense = index.config.heading_prior_points
    # The well-seen groups first: the vehicles among them (and the camera's) tell the sparse ones
    # the way the traffic runs (one-click's heading prior, see heading.traffic_heading).
    for members in (m for m in candidates if len(m) >= dense):
        made = shape_proposal(members, [])
        if made is not None:
            shaped.append(made)
    known = well_seen([*out, *(p for p, _ in shaped)], index, config)
    for members in (m for m in candidates if len(m) < dense):
        made = shape_proposal(members, known)
        if made is not None:
            shaped.append(made)
    # The biggest groups first: a piece the grid cut off a vehicle (its roof beyond a window's gap)
    # lies in that vehicle's box, and a box overlapping one already kept is the same object.
    for proposal, own in sorted(shaped, key=lambda item: -item[1].shape[0]):
        if proposal.score < config.min_score:
            continue  # no object: it hides none (a bush's group as big as a car holding a pedestrian)
        reach = float(np.hypot(*proposal.box.size[:2])) / 2 + config.part_margin
        near = [p for p in out if np.hypot(*np.subtract(p.box.center[:2], proposal.box.center[:2]))
                <= reach + float(np.hypot(*p.box.size[:2])) / 2]  # the boxes it can touch
        if not any(bev_iou(proposal.box, p.box) > config.overlap_iou
                   or np.mean(p.box.contains(own, config.part_margin)) >= config.part_share for p in near):
            out.append(proposal)
    out = [p for p in out if p.score >= config.min_score]  # masks' too
    if config.learned_score and (scorer := load_scorer()) is not None:
        out = scorer.rescore(index, out)  # what labelled real frames taught, the rules' score one input
    return sorted(out, key=lambda p: -p.score)


def _classed(index: FrameIndex, positions: np.ndarray, config: ProposalConfig,
             known: list[Box3D] = ()) -> tuple[Box3D, str] | None:
    """The box of a group of the frame's object points (positions (K,)) and the class its shape shows,
    or None where it shows none (clutter) or is longer than that class can be.  ``known``: the
    frame's well-seen vehicle boxes, whose way a sparse group's heading runs where they agree."""
    priors = index.config.size_priors
    traffic = None
    if known and len(positions) < index.config.heading_prior_points:
        traffic = traffic_heading(known, index.object_xyz[positions, :2].mean(axis=0), index.config)
    box, guessed = _fit(index, positions, None, traffic)
    xyz = index.object_xyz[positions]
    label = shape_class(xyz, box, guessed, config, reaches_top_beam(xyz, index.top_elevation, index.config))
    if label is None or label not in priors:
        return None
    if label == "Truck":
        # Boxed as wide as its body (see shape_class): strays beside a tanker made it 3.5 m wide
        local = box.to_local(xyz)[:, :2]
        k = int(np.argmin(np.ptp(local, axis=0)))  # across it
        lo, hi = np.percentile(local[:, k], [config.truck_width_trim, 100 - config.truck_width_trim])
        body = (local[:, k] >= lo) & (local[:, k] <= hi)
        if guessed != "Truck":
            box, _ = _fit(index, positions[body], "Truck", traffic)
        elif not body.all():  # one-click's own truck (a light one's cab and body seen whole keep their size)
            trimmed, again = _fit(index, positions[body], None, traffic)
            box = trimmed if again == "Truck" else box
    return None if _longer_than_class(box, priors[label], config) else (box, label)


def _before_backdrop(index: FrameIndex, positions: np.ndarray, config: ProposalConfig) -> np.ndarray | None:
    """The points of a group (object positions (K,)) in front of a backdrop it holds (a fence just
    beyond a car, see :func:`~latte.oneclick.backdrop.backdrop_line`), or None where it holds none."""
    # No click to keep: the sensor is in front of any backdrop
    split = before_backdrop(index.object_xyz[positions, :2], np.zeros(2), index.config, config.min_points)
    return None if split is None else positions[split[0]]


def _longer_than_class(box: Box3D, prior: tuple[float, float, float], config: ProposalConfig) -> bool:
    """Whether ``box`` is longer than a class of size ``prior`` can be (``max_length_ratio`` of its
    length plus ``max_length_margin``)."""
    return box.size[0] > prior[0] * config.max_length_ratio + config.max_length_margin
