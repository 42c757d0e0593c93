"""Following a tracked object by its own points: the points its box held in the frame before,
registered onto the next frame's points, move its box there.

A re-fit places a box anew on each frame's points, as a one-click does: where a face is hidden or
the points are sparse, it slides and turns from frame to frame, and a box's heading read off the
points is known only modulo 180 degrees.  Registration keeps the box where it sat on its points:
the annotator's placement, the extent of its hidden faces, its size and the direction it faces all
carry over, and only the object's motion is measured.  The motion is planar (x, y, heading; the
height follows the points), found by ICP (point to point, trimmed, the correspondences' search
radius shrinking) from the track's prediction; it stands only where most of the object's points
find their place again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from latte.geometry import Box3D, footprints_apart, wrap_angle
from latte.oneclick import FrameIndex
from latte.oneclick.boxquery import outside


@dataclass(frozen=True)
class RegisterConfig:
    """The registration's search and what it must find."""

    shape_margin: float = 0.1  # m: the object's points are those in its box grown by this
    low_cut: float = 0.2  # m above the box's bottom: lower points (ground residue, kerbs) take no part
    max_shape_points: int = 200  # the object's points, evenly thinned to at most this many
    gate: float = 0.8  # m: the next frame's points in the prediction grown by this take part
    max_target_points: int = 1000  # ...evenly thinned to at most this many for the correspondences
    start_radius: float = 0.8  # m: correspondences are looked for this far at first...
    end_radius: float = 0.2  # ...shrinking to this
    shrink: float = 0.7
    iterations: int = 20
    z_weight: float = 0.5  # heights count this much in finding correspondences (rings hit other heights)
    max_turn: float = 0.2  # rad a frame: a larger turn is no rigid object's
    max_climb: float = 0.3  # m a frame
    min_shape_points: int = 10  # fewer of the object's points and it is not registered
    inlier_radius: float = 0.2  # m: a point has found its place within this...
    min_inliers: float = 0.5  # ...and this share of them must have
    # A track without a velocity (seen once, or not for a while) is predicted where it was: registered from
    # there, it stands where this share of its points found their place; else it is searched for (a re-fit
    # over its reach) and registered from where that found it.
    still_inliers: float = 0.8
    beside_points: int = 2  # ...and at most this many of the frame's points (or this share of those the
    beside_share: float = 0.03  # box holds) lie within gate of its box outside it


@dataclass(frozen=True)
class Registration:
    """Where the object's box went, and how well its points found their place."""

    box: Box3D
    inliers: float  # share of the object's points that found their place
    held: int  # the frame's points the box holds (grown by inlier_radius)
    beside_xyz: np.ndarray  # (M, 3) the frame's points within gate of the box but not in it: something else,
    #                         or more of it

    @property
    def beside(self) -> int:
        return len(self.beside_xyz)

    def plainly_there(self, config: RegisterConfig, around: np.ndarray | None = None) -> bool:
        """Whether the object plainly is where its box went: its points found their place, and no
        more of the frame's points lie beside the box (an object that moved along a face of its own,
        seen from where it was, finds its place as well: only the points it moved onto tell).
        ``around``: the (M, 3) points that stood beside the object's box in the frame its points
        are from, moved here: beside points within ``inlier_radius`` of those were there before
        (a wall, a hedge, a car parked in the row), no place the object moved onto."""
        beside = self.beside
        if around is not None and len(around) and beside:
            dist, _ = cKDTree(around).query(self.beside_xyz, distance_upper_bound=config.inlier_radius)
            beside = int(np.count_nonzero(~np.isfinite(dist)))
        return self.inliers >= config.still_inliers and beside <= max(
            config.beside_points, config.beside_share * self.held)


def _held_and_beside(box: Box3D, xyz: np.ndarray, config: RegisterConfig) -> tuple[np.ndarray, np.ndarray]:
    """(N,) bool each: the (N, 3) ``xyz`` that ``box`` holds (grown by ``inlier_radius``), and those
    beside it (within ``gate`` of it across its footprint, within its height, not held)."""
    local = box.to_local(xyz)
    half = np.asarray(box.size) / 2
    held = np.all(np.abs(local) <= half + config.inlier_radius, axis=1)
    near = np.all(np.abs(local[:, :2]) <= half[:2] + config.gate, axis=1) & (np.abs(local[:, 2]) <= half[2])
    return held, near & ~held


def object_points(index: FrameIndex, box: Box3D, config: RegisterConfig) -> np.ndarray:
    """The (K, 3) non-ground points of ``index`` in ``box`` (grown by ``shape_margin``), those within
    ``low_cut`` of its bottom aside, evenly thinned to ``max_shape_points``."""
    xyz = index.object_xyz[index.in_box(box, config.shape_margin)]
    xyz = xyz[xyz[:, 2] >= box.center[2] - box.size[2] / 2 + config.low_cut]
    return xyz[:: max(1, -(-len(xyz) // config.max_shape_points))]


def points_around(index: FrameIndex, box: Box3D, config: RegisterConfig) -> np.ndarray:
    """The (M, 3) non-ground points of ``index`` that :class:`Registration` counts as beside ``box``
    (within ``gate`` of it, not in it grown by ``inlier_radius``)."""
    xyz = index.object_xyz[index.in_box(box, config.gate)]
    return xyz[_held_and_beside(box, xyz, config)[1]]


def register(shape: np.ndarray, last: Box3D, predicted: Box3D, index: FrameIndex,
             taken: list[Box3D] | None = None, turns: bool = True,
             config: RegisterConfig = RegisterConfig()) -> Registration | None:
    """Register the object's (K, 3) ``shape`` points, which its box ``last`` held (both in this
    frame's coordinates, where they were), onto ``index``'s points near ``predicted``, starting from
    the motion ``last`` -> ``predicted``; None where they do not find their place.  ``taken``: other
    tracks' boxes here, whose points are not this object's.  ``turns``: False for an object whose
    points say nothing of its heading (a walker): only its place is measured."""
    if len(shape) < config.min_shape_points:
        return None
    region = Box3D(predicted.center, tuple(s + 2 * config.gate for s in predicted.size[:2]) + (
        predicted.size[2] + 2 * config.gate,), predicted.yaw)
    target = index.object_xyz[index.in_box(region)]
    bottom = predicted.center[2] - predicted.size[2] / 2 + config.low_cut - config.max_climb
    target = target[target[:, 2] >= bottom]
    taken = [b for b in taken or () if not footprints_apart(b, region)]
    if taken:
        target = target[outside(target, taken)]
    if len(target) < config.min_shape_points:
        return None
    weight = np.array([1.0, 1.0, config.z_weight])
    # A near object's thousands of returns say no more of where it went than a thousand do; the
    # correspondences are looked for among those (what the box holds is counted on them all).
    matched_to = target[:: max(1, -(-len(target) // config.max_target_points))]
    tree = cKDTree(matched_to * weight, balanced_tree=False, compact_nodes=False)  # quicker to build, as quick to ask
    # The motion is kept as a turn about the last box's centre, then a shift.  (All in the tree's
    # coordinates, heights weighed: one product a step moves the points.)
    pivot = np.asarray(last.center, dtype=np.float64)
    local = (shape - pivot) * weight
    angle = wrap_angle(predicted.yaw - last.yaw) if turns else 0.0
    shift = np.asarray(predicted.center) - pivot
    radius = config.start_radius
    weighted = matched_to * weight  # the tree's points, as it holds them
    turned = np.eye(3)

    def moved_by(angle: float, centre: np.ndarray) -> np.ndarray:
        c, s = math.cos(angle), math.sin(angle)
        turned[0, 0], turned[0, 1], turned[1, 0], turned[1, 1] = c, s, -s, c  # its transpose
        out = local @ turned
        out += centre * weight
        return out

    for _ in range(config.iterations):
        centre = pivot + shift
        moved = moved_by(angle, centre)
        dist, j = tree.query(moved, distance_upper_bound=radius)
        ok = dist < np.inf
        count = int(np.count_nonzero(ok))
        if count < config.min_shape_points:
            return None
        a, b = moved[ok], weighted[j[ok]]
        ca, cb = a.sum(axis=0) / count, b.sum(axis=0) / count
        turn = 0.0
        if turns:
            h = a[:, :2].T @ b[:, :2] - count * np.outer(ca[:2], cb[:2])
            turn = math.atan2(h[0, 1] - h[1, 0], h[0, 0] + h[1, 1])
        # Turn about the matched points' centre, then move them onto theirs.
        ct, st = math.cos(turn), math.sin(turn)
        dx, dy = centre[0] - ca[0], centre[1] - ca[1]
        new_x, new_y = ct * dx - st * dy + cb[0], st * dx + ct * dy + cb[1]
        climb = float(cb[2] - ca[2]) / config.z_weight
        step = math.hypot(new_x - centre[0], new_y - centre[1])
        angle = wrap_angle(angle + turn)
        shift = np.array([new_x - pivot[0], new_y - pivot[1], shift[2] + climb])
        if step < 0.005 and abs(turn) < 0.001 and abs(climb) < 0.005 and radius <= config.end_radius:
            break
        radius = max(config.end_radius, radius * config.shrink)
    if abs(wrap_angle(angle)) > config.max_turn or abs(shift[2]) > config.max_climb:
        return None
    dist, _ = tree.query(moved_by(angle, pivot + shift), distance_upper_bound=config.inlier_radius)
    found = float(np.mean(dist < np.inf))
    if found < config.min_inliers:
        return None
    centre = pivot + shift
    box = Box3D(tuple(float(v) for v in centre), last.size, wrap_angle(last.yaw + angle))
    held, beside = _held_and_beside(box, target, config)
    return Registration(box, found, int(np.count_nonzero(held)), target[beside])
