"""The heading of the traffic around a place: what a sparse cluster's points cannot tell.

A far car seen with a couple of dozen points, or only its roof behind another car, shows
no L-shape to read: its fitted heading is as likely 90 degrees off as right.  The vehicles
around it that are well seen (the frame's boxes: an annotator's, or the proposals of its
dense groups) mostly share one direction, the road's.  Where those within reach agree,
their direction (modulo 180 degrees: a box's heading is mod pi) is the sparse cluster's
prior; where they disagree (a crossing, a car park), there is none.

Which way along that axis a vehicle faces (:func:`facing`): a car's cabin and roof stand behind
its bonnet, a van's and a lorry's trailer behind the cab's front, so the highest points of a
well-seen vehicle lie behind its middle (on the tuning part's 22 vehicles of 100 points or more,
all of them).  Where too few points show that, the ego road's traffic side decides.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from latte.geometry import Box3D, turned_around
from latte.oneclick.config import OneClickConfig


def traffic_heading(neighbours: Sequence[Box3D], xy: np.ndarray, config: OneClickConfig) -> float | None:
    """The direction (rad, in [0, pi)) the vehicle boxes ``neighbours`` within ``config.heading_reach``
    of (2,) ``xy`` share, or None where fewer than ``config.heading_min_boxes`` are that near or
    they disagree: their headings' spread (the circular deviation of twice their yaws, halved)
    is more than ``config.heading_spread`` (rad)."""
    xy = np.asarray(xy, dtype=np.float64).reshape(2)
    yaws = [b.yaw for b in neighbours
            if math.hypot(b.center[0] - xy[0], b.center[1] - xy[1]) <= config.heading_reach]
    if len(yaws) < config.heading_min_boxes:
        return None
    doubled = 2.0 * np.asarray(yaws)
    c, s = float(np.mean(np.cos(doubled))), float(np.mean(np.sin(doubled)))
    resultant = math.hypot(c, s)
    if resultant <= 0.0 or math.sqrt(-2.0 * math.log(min(resultant, 1.0))) / 2.0 > config.heading_spread:
        return None
    return (math.atan2(s, c) / 2.0) % math.pi


def facing(box: Box3D, xyz: np.ndarray, config: OneClickConfig) -> tuple[Box3D, str]:
    """``box`` (a vehicle's, fitted to its (K, 3+) points ``xyz``) turned to face its front, and what
    said so: ``"shape"`` (its highest points lie behind its middle), ``"road"`` (the ego road's traffic
    side) or ``"unknown"`` (crossing the ego road, too few points: left as fitted)."""
    c, s = math.cos(box.yaw), math.sin(box.yaw)
    xyz = np.asarray(xyz, dtype=np.float64)
    if len(xyz) >= config.facing_points:
        k = min(len(xyz) - 1, int((1.0 - config.facing_top) * (len(xyz) - 1)))
        top = xyz[np.argpartition(xyz[:, 2], k)[k:]]  # the highest facing_top share of the points
        along = (top[:, 0] - box.center[0]) * c + (top[:, 1] - box.center[1]) * s
        behind = float(np.mean(along)) / max(box.size[0], 1e-6)
        if abs(behind) >= config.facing_offset:
            return (box if behind < 0 else turned_around(box)), "shape"
    if abs(c) >= math.sqrt(0.5):  # along the ego road
        side = 1.0 if config.traffic_side == "right" else -1.0
        oncoming = side * box.center[1] > config.lane_half_width  # over on the other side of the road
        ahead = c > 0  # faces the way the sensor looks
        return (box if ahead != oncoming else turned_around(box)), "road"
    return box, "unknown"

