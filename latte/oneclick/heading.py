"""The heading of the traffic around a place: what a sparse cluster's points cannot tell.

A far car seen with a couple of dozen points, or only its roof behind another car, shows
no L-shape to read: its fitted heading is as likely 90 degrees off as right.  The vehicles
around it that are well seen (the frame's boxes: an annotator's, or the proposals of its
dense groups) mostly share one direction, the road's.  Where those within reach agree,
their direction (modulo 180 degrees: a box's heading is mod pi) is the sparse cluster's
prior; where they disagree (a crossing, a car park), there is none.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from latte.geometry import Box3D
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
