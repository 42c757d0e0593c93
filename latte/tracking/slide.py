"""Where a track seen once went: its object's points slid along its heading (and a little across)
over the next frame's points, the place they fit best, where that place stands clear of all others.

A track without a velocity (seen once, or unseen for a while) is predicted where it was, and may
have moved up to its class's reach along its heading.  Its points registered from the old place
stand where the object plainly is still there; else, before the costly re-fit searches the whole
reach with one-clicks, the points are slid over it on a voxel grid: each shift counts the object's
points that land on the frame's points.  An object that moved with an end in view fits best at one
shift; one seen only along a flat side fits as well at many, and is left to the re-fit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from latte.geometry import Box3D, footprints_apart
from latte.oneclick import FrameIndex
from latte.oneclick.boxquery import outside


@dataclass(frozen=True)
class SlideConfig:
    """The grid the points are slid on, and how clear the best shift must stand."""

    cell: float = 0.1  # m, along and across: the shifts' step as well
    z_cell: float = 0.25  # m: rings of the next frame hit other heights
    min_share: float = 0.7  # of the object's points must land on points at the best shift...
    clear_by: float = 0.5  # ...and at shifts this far (m) from it at most this share of the best's
    clear_share: float = 0.8
    refine_radius: float = 0.3  # m: registered from the best shift, correspondences are first looked for this far


def slide(shape: np.ndarray, last: Box3D, predicted: Box3D, index: FrameIndex, along: float, across: float,
          low_cut: float, taken: list[Box3D] | None = None, config: SlideConfig = SlideConfig()) -> Box3D | None:
    """``predicted`` moved by the shift along and across its heading (up to ``along`` and ``across``
    m) at which the object's (K, 3) ``shape`` points, which its box ``last`` held, land on most of
    ``index``'s points (those of ``taken`` aside, and those lower than ``low_cut`` over its bottom);
    None where no shift stands clear (see :class:`SlideConfig`)."""
    if len(shape) == 0:
        return None
    half = np.asarray(predicted.size) / 2
    reach = np.array([along, across, 0.0]) + config.cell
    region = Box3D(predicted.center, tuple(2 * (half + reach) + (0.0, 0.0, 2 * config.z_cell)), predicted.yaw)
    xyz = index.object_xyz[index.in_box(region)]
    xyz = xyz[xyz[:, 2] >= predicted.center[2] - half[2] + low_cut]
    taken = [b for b in taken or () if not footprints_apart(b, region)]
    if taken:
        xyz = xyz[outside(xyz, taken)]
    if len(xyz) < config.min_share * len(shape):
        return None
    steps = np.array([config.cell, config.cell, config.z_cell])
    lo = -(half + reach) - (0.0, 0.0, config.z_cell)
    target = np.floor((predicted.to_local(xyz) - lo) / steps).astype(np.int64)
    dims = np.floor(2 * (half + reach + (0.0, 0.0, config.z_cell)) / steps).astype(np.int64) + 3
    grid = np.zeros(dims, dtype=bool)
    target = target[np.all((target >= 0) & (target < dims - 2), axis=1)] + (1, 1, 0)
    grid[target[:, 0], target[:, 1], target[:, 2]] = True
    # A point lands on the frame's points where one lies in its cell or a neighbouring one across.
    near = grid.copy()
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            if dx or dy:
                near[max(dx, 0):dims[0] + min(dx, 0), max(dy, 0):dims[1] + min(dy, 0)] |= \
                    grid[max(-dx, 0):dims[0] + min(-dx, 0), max(-dy, 0):dims[1] + min(-dy, 0)]
    own = np.floor((last.to_local(shape) - lo) / steps).astype(np.int64) + (1, 1, 0)
    own = own[np.all((own >= 0) & (own < dims), axis=1)]
    n_along = int(round(along / config.cell))
    n_across = int(round(across / config.cell))
    shifts_x = np.arange(-n_along, n_along + 1)
    shifts_y = np.arange(-n_across, n_across + 1)
    ix = np.clip(own[:, 0, None, None] + shifts_x[None, :, None], 0, dims[0] - 1)
    iy = np.clip(own[:, 1, None, None] + shifts_y[None, None, :], 0, dims[1] - 1)
    iz = np.broadcast_to(own[:, 2, None, None], ix.shape[:1] + (len(shifts_x), len(shifts_y)))
    scores = near[ix, iy, iz].sum(axis=0)  # (shifts along, shifts across)
    k, m = np.unravel_index(int(np.argmax(scores)), scores.shape)
    best = int(scores[k, m])
    if best < config.min_share * len(shape):
        return None
    gx, gy = np.meshgrid(shifts_x - shifts_x[k], shifts_y - shifts_y[m], indexing="ij")
    far = np.hypot(gx, gy) * config.cell >= config.clear_by
    if far.any() and scores[far].max() > config.clear_share * best:
        return None  # it fits as well elsewhere: a flat side, or a row of alike objects
    shift = np.array([shifts_x[k] * config.cell, shifts_y[m] * config.cell])
    c, s = np.cos(predicted.yaw), np.sin(predicted.yaw)
    x = predicted.center[0] + c * shift[0] - s * shift[1]
    y = predicted.center[1] + s * shift[0] + c * shift[1]
    return Box3D((float(x), float(y), predicted.center[2]), predicted.size, predicted.yaw)
