"""Whole-frame proposals: a box for every object the frame shows, with a class and a score.

Camera instances propose first where a frame has masks: each instance's points (its
depth cluster, as fusion gave them) are fitted with that class's prior.  The points no
mask took are grouped into objects by connected cells of a bird's-eye grid (0.25 m:
neighbouring cars a door's width apart stay apart), fitted like a one-click cluster,
and kept when their shape is one of the classes': walls, hedges, poles and kerbs are
not.  Nothing is saved; every proposal is unverified.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from latte.geometry import Box3D, bev_iou, within
from latte.oneclick.backdrop import backdrop_line, before_backdrop
from latte.oneclick.boxfit import cell_tops, reaches_top_beam, stood_on_ground
from latte.oneclick.config import NoObjectError
from latte.oneclick.heading import traffic_heading
from latte.oneclick.index import FrameIndex
from latte.oneclick.policy import VEHICLE_CLASSES, fit_on_index, one_click
from latte.sensor import REFERENCE_SENSOR, SensorModel


@dataclass(frozen=True)
class ProposalConfig:
    """Settings of whole-frame proposals (metres unless said)."""

    max_range: float = 60.0  # objects farther than this are not proposed
    cell: float = 0.25  # bird's-eye grid cell: connected occupied cells are one object
    min_height: float = 0.2  # points lower than this above the ground take no part (kerbs, ground residue)
    max_height: float = 4.0  # ...nor higher ones (canopies, bridges, signs)
    min_points: int = 12  # smaller groups are noise
    min_mask_points: int = 8  # an instance with fewer points proposes no box
    max_extent: float = 20.0  # groups longer than this are buildings or hedges
    # Far away the beams spread and a vehicle's points come apart (a car's bumper and its boot lid 0.4 m
    # apart at 35 m): groups from join_from m out whose gap along the line of sight is at most join_per_metre
    # of their range (and at most a cell across it) are one where together they are no bigger than
    # join_size (length, width: a van's footprint)
    join_from: float = 15.0
    join_per_metre: float = 0.015
    join_size: tuple[float, float] = (5.4, 2.2)
    max_length_ratio: float = 1.6  # a box longer than its class's prior by this factor is not that class...
    max_length_margin: float = 2.0  # ...plus this margin
    min_mask_score: float = 0.3  # instances scored lower propose nothing
    # A proposal scored lower is no object (a bush, a kerb stone, a piece of a wall: 70 of the 105
    # false proposals in the real frames' camera view, against 2 of the 34 right ones, cars of 16-18 points)
    min_score: float = 0.02
    known_score: float = 0.5  # well-seen vehicles scored this much tell sparse groups the traffic's way
    overlap_iou: float = 0.3  # a shape proposal overlapping a mask proposal this much (BEV) is the same object,
    #                           and so is one overlapping a bigger group's (more points) shape proposal,
    part_share: float = 0.5  # or one with this share of its points in such a proposal's box grown by
    part_margin: float = 0.1  # this (m): a piece of that object
    full_points: int = 60  # a proposal with this many points is as sure as its shape allows
    sparse_floor: float = 0.2  # ...one with a handful of points this share of it
    people: tuple[str, ...] = ("Pedestrian", "Cyclist")
    small_shape: float = 0.7  # points alone cannot tell people from a post or a bush of their size: their
    #                           shape scores are worth this much
    # People's heights vary little (KITTI's pedestrians 1.76 +- 0.11 m): a pedestrian's or a cyclist's box
    # taller than its prior scores exp(-(log excess / person_height_spread)^2 / 2) of its shape score (a
    # box seen shorter is a sparse view, its top and feet between beams); posts and trunks are taller
    person_height_spread: float = 0.1
    truck_length: tuple[float, float] = (6.0, 18.0)  # a group this long (buses too),
    truck_max_width: float = 3.2  # at most this wide as seen (side-on a truck shows little of its width)
    truck_width_trim: float = 0.5  # % of the points at each side left out of that width (mirrors, strays)
    truck_min_height: float = 2.2  # and this tall (or cut by the highest beam) is a truck: one-click's size
    #                                guess stops at 6 m
    pedestrian_min_side: float = 0.3  # a pedestrian's points span at least this (poles span less)
    pedestrian_max_height: float = 2.2  # and rise at most this (poles and posts rise more)
    skin: float = 0.25  # an object's points lie this near its faces turned to the sensor...
    top_cell: float = 0.3  # m: the bird's-eye cells whose top points are on the upper surface
    solid_share: tuple[float, float] = (0.4, 0.8)  # ...this share of them scores 0 .. 1 (vegetation is hollow)
    ring: tuple[float, float] = (0.2, 0.8)  # an object stands in free space: points in this band around its box
    above: tuple[float, float] = (0.15, 1.0)  # m over its top: points there count as in the band (a trunk)
    ring_share: float = 0.3  # (m outside its sides) as many as this share of its own points score 0 (a piece of
    #                          a wall or a hedge row the grid cut off; the structure goes on beside it)
    smooth_is_solid: tuple[str, ...] = ("Truck", "Tram")  # classes whose smooth surface counts as solid (see propose)
    # A vehicle's panels are smooth along each beam's scan line, leaves and twigs are not: the median
    # jump of a point's range off the mean of its two neighbours on the scan line (at most scan_step
    # azimuth steps apart, and scan_ring beam steps in elevation: the same beam) scores 1 up to rough[0]
    # (m) and 0 from rough[1] (range noise alone makes about a centimetre); fewer than rough_samples
    # such points tell nothing.  (Real KITTI: most vehicles 1-2.5 cm, a few far ones up to 5; hedges 6-22 cm.)
    scan_step: float = 1.4
    scan_ring: float = 0.4
    rough: tuple[float, float] = (0.05, 0.10)
    rough_samples: int = 8
    rough_probes: int = 300  # points of a group whose jumps are measured, evenly strided
    # The sensor the point counts (PROPOSAL_POINT_COUNTS) are set for, and whose beams' angles the
    # height and smoothness scores read; the reference sensor's by default (see for_sensor)
    sensor: SensorModel = REFERENCE_SENSOR

    def for_sensor(self, sensor: SensorModel) -> ProposalConfig:
        """These settings as the recording's ``sensor`` sees objects (its density scales the point
        counts); the same settings again for the sensor they are set for."""
        if sensor == self.sensor:
            return self
        was = min(1.0, self.sensor.density)
        return replace(self, sensor=sensor, **{name: sensor.points(round(getattr(self, name) / was))
                                               for name in PROPOSAL_POINT_COUNTS})


# Noise floors, and the count that makes a proposal well seen (its faces covered: half the points
# through half the beams; scaled, the synthetic scenes seen by 32 beams got 34 sure proposals, not 31)
PROPOSAL_POINT_COUNTS = ("min_points", "min_mask_points", "full_points")


@dataclass(frozen=True)
class Proposal:
    """A proposed ``box`` of class ``label`` with ``score`` in [0, 1], from ``source`` ("masks" or "shape"),
    fitted to ``points`` frame points."""

    box: Box3D
    label: str
    score: float
    source: str
    points: int


def _fit(index: FrameIndex, positions: np.ndarray, label: str | None,
         traffic: float | None = None) -> tuple[Box3D, str | None]:
    return fit_on_index(index, index.object_xyz[positions], index.config, label, traffic)


def well_seen(proposals, index: FrameIndex, config: ProposalConfig = ProposalConfig()) -> list[Box3D]:
    """The boxes of the vehicle ``proposals`` sure enough (``known_score``) and seen with enough points
    (one-click's ``heading_prior_points``) to tell sparse clusters the way the traffic runs."""
    return [p.box for p in proposals if p.label in VEHICLE_CLASSES and p.score >= config.known_score
            and p.points >= index.config.heading_prior_points]


def _shape_score(box: Box3D, xyz: np.ndarray, label: str, priors: dict, config: ProposalConfig,
                 least_solid: float = 0.0, hidden_below: bool = False) -> float:
    """How much a fitted box looks like its class: 1 at the prior's size, less the farther its sides
    are; times how solid it is, the share of its points on the faces turned to the sensor or on its
    upper surface (a vehicle shows the LiDAR its sides and roof, a bush or a tree scatters points
    through its volume), at least ``least_solid``.  ``hidden_below``: the fit stood the points on
    the ground, its lower part hidden by something nearer (a pedestrian behind a parked car), so
    the height they show runs from the box's bottom."""
    length, width, height = priors[label]
    if label == "Truck" and box.size[0] < config.truck_length[0]:
        # Shorter than a truck's prior can complete: one-click saw a light truck's cab and cargo
        # body apart (boxfit.cab_and_body); it is as big as a van.
        length, width, height = priors["Van"]
    err = [abs(math.log(max(s, 0.05) / p)) for s, p in zip(box.size, (length, width, height), strict=True)]
    # The height the points show, before the prior completed the box...
    rise = float(xyz[:, 2].max() - (box.bottom_z if hidden_below else xyz[:, 2].min()))
    # ...which falls short of the object's by a beam gap on average (its top and its feet lie between
    # beams: half a gap each; stood on the ground, only its top's)
    rise += (0.5 if hidden_below else 1.0) * config.sensor.vertical_step * float(np.hypot(*box.center[:2]))
    err[2] = max(err[2], abs(math.log(max(min(rise, height), 0.05) / height)))
    size_score = math.exp(-(err[0] ** 2 + err[1] ** 2 + 2 * err[2] ** 2))
    if label in config.people:
        over = max(0.0, math.log(max(box.size[2], 0.05) / height))
        size_score *= math.exp(-0.5 * (over / config.person_height_spread) ** 2)
    local = box.to_local(xyz)[:, :2]
    sensor = box.to_local(np.zeros((1, 3)))[0, :2]
    half = np.asarray(box.size[:2]) / 2
    faces = np.where(sensor < 0, -half, half)  # the face on the sensor's side, along each axis
    near = np.min(np.abs(local - faces), axis=1) <= config.skin
    # Seen from above (a roof, a bonnet under a sensor mounted higher), the surface is the top of
    # each bird's-eye cell: those points are on a face too.
    tops, cell = cell_tops(local, xyz[:, 2], config.top_cell)
    near |= xyz[:, 2] >= tops[cell] - config.skin
    lo, hi = config.solid_share
    solid = max(float(np.clip((near.mean() - lo) / (hi - lo), 0.0, 1.0)), least_solid)
    return float(size_score * solid)


def _free_space(index: FrameIndex, box: Box3D, own: np.ndarray, config: ProposalConfig) -> float:
    """1 when nothing stands in a band around the box's footprint, 0 when the band holds
    ``ring_share`` as many points as the box's own (N, 3) ``own``: walls and hedges go on past a
    piece of them.  A backdrop behind the object (a fence beyond a parked car's far side, see
    :func:`~latte.oneclick.backdrop.backdrop_line`) is no part of it and does not count."""
    inner, outer = config.ring
    half = np.asarray(box.size[:2]) / 2
    near = index.near(np.asarray(box.center), float(np.hypot(*(half + outer))))
    xyz = index.object_xyz[near]
    rise = xyz[:, 2] - index.ground_model.ground_z(xyz[:, :2])
    local = np.abs(box.to_local(xyz)[:, :2])
    beside = (rise >= config.min_height) & (xyz[:, 2] <= box.top_z)
    band = beside & within(local, half + outer) & ~within(local, half + inner)
    # Nothing stands on an object's top either: a tree trunk goes on up into its crown.
    above = (xyz[:, 2] > box.top_z + config.above[0]) & (xyz[:, 2] <= box.top_z + config.above[1]) \
        & within(local, half + inner)
    if band.any():
        centre = own[np.argmin(np.linalg.norm(own[:, :2] - own[:, :2].mean(axis=0), axis=1)), :2]
        line = backdrop_line(np.concatenate([own[:, :2], xyz[band, :2]]), centre, index.config)
        if line is not None:
            band &= xyz[:, :2] @ line[0] < line[1]
    crowded = band.sum() + above.sum()
    return float(np.clip(1.0 - crowded / (config.ring_share * max(len(own), 1)), 0.0, 1.0))


def _smooth(xyz: np.ndarray, config: ProposalConfig) -> float:
    """1 for a surface as smooth along the scan lines as a vehicle's panels, 0 for one as rough as
    a hedge's (see ``ProposalConfig.rough``), from a group's (N, 3) points (the sensor at the origin)."""
    if len(xyz) < 3:
        return 1.0
    r = np.linalg.norm(xyz, axis=1)
    heading = math.atan2(float(xyz[:, 1].mean()), float(xyz[:, 0].mean()))
    azimuth = np.degrees(np.arctan2(xyz[:, 1], xyz[:, 0]) - heading)
    azimuth = (azimuth + 180.0) % 360.0 - 180.0  # about the group's own direction: no wrap at the back
    elevation = np.degrees(np.arcsin(np.clip(xyz[:, 2] / np.maximum(r, 1e-6), -1.0, 1.0)))
    angles = np.column_stack([azimuth, elevation])
    probe = np.arange(0, len(xyz), max(1, len(xyz) // config.rough_probes))  # a median needs no more
    _, nearest = cKDTree(angles).query(angles[probe], k=3)
    a, b = nearest[:, 1], nearest[:, 2]
    da, db = azimuth[a] - azimuth[probe], azimuth[b] - azimuth[probe]
    step = config.scan_step * math.degrees(config.sensor.azimuth_step)
    ring = config.scan_ring * math.degrees(config.sensor.vertical_step)
    line = (da * db < 0) & (np.abs(da) <= step) & (np.abs(db) <= step) \
        & (np.abs(elevation[a] - elevation[probe]) <= ring) & (np.abs(elevation[b] - elevation[probe]) <= ring)
    if np.count_nonzero(line) < config.rough_samples:
        return 1.0
    jump = float(np.median(np.abs(r[probe[line]] - (r[a[line]] + r[b[line]]) / 2)))
    lo, hi = config.rough
    return float(np.clip((hi - jump) / (hi - lo), 0.0, 1.0))


def _shape_class(xyz: np.ndarray, box: Box3D, label: str | None, config: ProposalConfig,
                 top_cut: bool = False) -> str | None:
    """The class a group's points and fitted box show, or None for clutter.  ``top_cut``: the frame's
    highest beam cut the group's top (a truck beside the sensor shows 2 m of its 3.9)."""
    local = box.to_local(xyz)
    seen = np.ptp(local, axis=0)  # the points' own extent (before the prior completed the box)
    long = max(seen[0], seen[1])
    if label is None:
        # Its width as its body shows it: a tanker's mirror and a few strays beside it are not
        body_lo, body_hi = np.percentile(local[:, :2], [config.truck_width_trim, 100 - config.truck_width_trim],
                                         axis=0)
        wide = float(min(body_hi - body_lo))
        lo, hi = config.truck_length
        if lo <= long <= hi and (seen[2] >= config.truck_min_height or top_cut) and wide <= config.truck_max_width:
            return "Truck"
        return None
    if label == "Pedestrian" and (long < config.pedestrian_min_side or box.size[2] > config.pedestrian_max_height):
        return None
    return label


def propose(index: FrameIndex, fusion=None, config: ProposalConfig = ProposalConfig()) -> list[Proposal]:
    """Propose a box for every object of a frame.

    ``index``: the frame's one-click index (its config's priors and fitting).  ``fusion``: the
    frame's camera fusion where it has masks (``latte.fusion.frame.FrameFusion``: ``instances``,
    each frame point's instance ``ids`` (N,) and ``in_view`` (N,)); then the camera has the say in
    its view (groups of points it sees but no mask took are not proposed) and shape alone
    proposes outside it.  Returns proposals, best score first.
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
    groups = _joined(xyz[usable, :2], _groups(xyz[usable, :2], config.cell), config)  # (len(usable),)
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
        smooth = _smooth(xyz[positions], config) if smooth_solid else 1.0
        hidden = stood_on_ground(xyz[positions], box, index.config)  # its lower part hidden by something nearer
        score = _shape_score(box, xyz[positions], label, priors, config, smooth if smooth_solid else 0.0, hidden) \
            * (config.sparse_floor + (1 - config.sparse_floor) * confidence) \
            * _free_space(index, box, xyz[positions], config) \
            * (config.small_shape if label in config.people else 1.0)
        if score > 0:
            score *= smooth if smooth_solid else _smooth(xyz[positions], config)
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
    return sorted((p for p in out if p.score >= config.min_score), key=lambda p: -p.score)  # masks' too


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
    label = _shape_class(xyz, box, guessed, config, reaches_top_beam(xyz, index.top_elevation, index.config))
    if label is None or label not in priors:
        return None
    if label == "Truck":
        # Boxed as wide as its body (see _shape_class): strays beside a tanker made it 3.5 m wide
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


def _joined(xy: np.ndarray, groups: np.ndarray, config: ProposalConfig) -> np.ndarray:
    """``groups`` (N,) of (N, 2) positions with far pieces of one object joined (see
    ``ProposalConfig.join_from``), renumbered 0..G-1."""
    if len(groups) == 0:
        return groups
    count = int(groups.max()) + 1
    by_group = np.argsort(groups, kind="stable")
    bounds = np.searchsorted(groups[by_group], np.arange(count + 1))
    ordered = xy[by_group]
    lo, hi = np.minimum.reduceat(ordered, bounds[:-1]), np.maximum.reduceat(ordered, bounds[:-1])
    small = np.hypot(*(hi - lo).T) <= float(np.hypot(*config.join_size))
    far = np.hypot(xy[:, 0], xy[:, 1]) >= config.join_from
    candidates = np.flatnonzero(far & small[groups])
    if len(candidates) < 2:
        return groups
    # The beams spread in elevation, not in azimuth: the gaps they leave run along the line of sight
    # (a sloping surface's beams land deeper one after another); across it a scan line is dense.
    # In log range and azimuth (which wraps round behind the sensor), scaled so that the near pairs'
    # steps are at most 1 in both (a gap along the line of sight grows with the range; a cell across
    # it is the widest angle at join_from), a superset of them is found at once (a hair over 1 for
    # rounding), then measured as they are.
    cxy = xy[candidates]
    per_step = math.asin(config.cell / config.join_from)
    turn = 2 * math.pi / per_step
    warped = np.column_stack([np.log(np.hypot(cxy[:, 0], cxy[:, 1])) / -math.log1p(-config.join_per_metre),
                              np.arctan2(cxy[:, 1], cxy[:, 0]) % (2 * math.pi) / per_step])
    warped[:, 1] %= turn  # an azimuth a hair under 2 pi scales to the turn itself
    pairs = cKDTree(warped, boxsize=[0.0, turn]).query_pairs(1.01, p=np.inf, output_type="ndarray")
    a, b = candidates[pairs[:, 0]], candidates[pairs[:, 1]]
    apart = groups[a] != groups[b]
    a, b = a[apart], b[apart]
    r = np.hypot(xy[a, 0], xy[a, 1])
    sight = xy[a] / r[:, None]
    d = xy[b] - xy[a]
    deep = np.abs(np.sum(d * sight, axis=1))
    side = np.abs(d[:, 0] * sight[:, 1] - d[:, 1] * sight[:, 0])
    near = (deep <= config.join_per_metre * r) & (side <= config.cell)
    if not near.any():
        return groups
    # Each pair of pieces once, at its nearest points' gap.
    ga, gb = np.minimum(groups[a[near]], groups[b[near]]), np.maximum(groups[a[near]], groups[b[near]])
    gap = np.hypot(deep[near], side[near])
    order = np.lexsort((gap, gb, ga))
    key = ga[order] * count + gb[order]
    first = order[np.r_[True, key[1:] != key[:-1]]]
    # The nearest pieces first
    links = sorted(zip(gap[first].tolist(), ga[first].tolist(), gb[first].tolist(), strict=True))
    members: dict[int, np.ndarray] = {}

    def points(g: int) -> np.ndarray:
        if g not in members:
            members[g] = xy[by_group[bounds[g]:bounds[g + 1]]]
        return members[g]

    parent = np.arange(count)

    def root(g: int) -> int:
        while parent[g] != g:
            parent[g] = parent[parent[g]]
            g = parent[g]
        return g

    for _, g1, g2 in links:
        r1, r2 = root(g1), root(g2)
        if r1 == r2:
            continue
        both = np.concatenate([points(r1), points(r2)])
        if _fits(both, config.join_size):
            parent[r2] = r1
            members[r1] = both
    roots = np.array([root(g) for g in range(count)])
    return np.unique(roots, return_inverse=True)[1][groups]


def _fits(xy: np.ndarray, size: tuple[float, float], headings: int = 12) -> bool:
    """Whether (N, 2) positions fit a rectangle of ``size`` (length, width) at one of ``headings``
    orientations."""
    for theta in np.arange(headings) * (np.pi / headings):
        c, s = math.cos(theta), math.sin(theta)
        along, across = np.ptp(xy @ np.array([c, s])), np.ptp(xy @ np.array([-s, c]))
        if along <= size[0] and across <= size[1]:
            return True
    return False


def _groups(xy: np.ndarray, cell: float) -> np.ndarray:
    """The connected group (8-neighbour occupied cells of size ``cell``) of each (N, 2) position."""
    if len(xy) == 0:
        return np.zeros(0, dtype=np.int64)
    cells = np.floor(xy / cell).astype(np.int64)
    cells -= cells.min(axis=0)
    grid = np.zeros(cells.max(axis=0) + 1, dtype=bool)
    grid[cells[:, 0], cells[:, 1]] = True
    labels, _ = ndimage.label(grid, structure=np.ones((3, 3), dtype=bool))
    return labels[cells[:, 0], cells[:, 1]].astype(np.int64) - 1
