"""Boxes placed by hand: a footprint on the ground, the height of its class's size prior.

Where one-click cannot help (a refused cluster, an object with too few points), the
annotator draws the footprint, or takes the class's prior footprint at the click; the
box then stands on the frame's ground with the prior's height.  LiDAR frame,
metres, yaw about +z.
"""

from __future__ import annotations

import numpy as np

from latte.geometry import Box3D, wrap_angle
from latte.ground import GroundModel
from latte.oneclick import SIZE_PRIORS
from latte.oneclick.index import FrameIndex

MIN_SIDE = 0.1  # m: a thinner footprint is a slip of the mouse, not an object
MAX_SIDE = 30.0  # m: longer than any class (a tram is ~16 m, a semi-trailer ~17 m)


def place_box(
    ground: GroundModel | FrameIndex,
    center_xy: tuple[float, float],
    label: str,
    size_lw: tuple[float, float] | None = None,
    yaw: float = 0.0,
    priors: dict[str, tuple[float, float, float]] | None = None,
) -> Box3D:
    """Stand a box of class ``label`` on the ground at ``center_xy`` (LiDAR frame, metres).

    ``size_lw`` (length along ``yaw``, width) is the drawn footprint; without it the
    class prior's.  The height is always the prior's; the bottom is the ground's z under the
    centre: with a frame's :class:`~latte.oneclick.index.FrameIndex`, the road around it
    (``ground_under``), with a bare :class:`~latte.ground.GroundModel`, its plane.  Raises
    ValueError for an unknown class or an implausible footprint.  ``priors``: the classes' sizes
    (the index's config's where ``ground`` is a frame's index, else KITTI's).
    """
    priors = priors if priors is not None else _priors(ground)
    if label not in priors:
        raise ValueError(f"no size prior for class {label!r}; one of {', '.join(priors)}")
    length, width, height = priors[label]
    if size_lw is not None:
        length, width = (float(v) for v in size_lw)
        if not (MIN_SIDE <= min(length, width) and max(length, width) <= MAX_SIDE):
            raise ValueError(f"a footprint's sides must be {MIN_SIDE}-{MAX_SIDE} m, got {length:.2f} x {width:.2f}")
    x, y = (float(v) for v in center_xy)
    if isinstance(ground, FrameIndex):
        bottom = ground.ground_under(np.array([x, y]))
    else:
        bottom = float(ground.ground_z(np.array([[x, y]]))[0])
    return Box3D(center=(x, y, bottom + height / 2), size=(length, width, height), yaw=float(wrap_angle(yaw)))


def refused_click_offer(ground: GroundModel | FrameIndex, click_xy: tuple[float, float], label: str | None,
                        oversized: bool) -> tuple[str, Box3D]:
    """What to offer where one-click found no object: ``(class, box)`` standing at the click.

    The class asked for or seen by the camera where it has a prior; else a Truck when the
    cluster was refused for its size (trucks and buses beside walls), else a Car.
    """
    guess = label if label in _priors(ground) else ("Truck" if oversized else "Car")
    return guess, place_box(ground, click_xy, guess)


def _priors(ground: GroundModel | FrameIndex) -> dict[str, tuple[float, float, float]]:
    return ground.config.size_priors if isinstance(ground, FrameIndex) else SIZE_PRIORS

