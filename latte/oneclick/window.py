"""The repair of merged and sparse vehicle clusters: the prior-sized footprint that best explains them.

A cluster much bigger than a car has merged with a wall, hedge or neighbour; a much
smaller one is a sparse view whose other parts are separate clusters.  Either way the
footprint of the prior's size holding the click is searched that best explains the
points as a solid object: points on its faces turned to the sensor count for it,
points hidden inside it or crowding the free space around it count against it.
"""

from __future__ import annotations

import math

import numpy as np

from latte.oneclick.config import OneClickConfig


def best_window(
    xyz: np.ndarray, seed: np.ndarray, size: tuple[float, float], config: OneClickConfig,
    sensor: tuple[float, float] = (0.0, 0.0),
) -> np.ndarray:
    """Return the (N,) mask of points in the best prior-sized footprint holding the seed.

    Footprints of ``size`` (length, width) are tried over ``window_yaws`` headings
    in [0, pi) (those within ``window_heading`` where set) and positions on a
    ``window_step`` grid that keep the seed inside.
    A solid object shows the sensor only its near faces, so a footprint scores the
    points within ``window_skin`` of a face turned to the sensor, less
    ``window_penalty`` for each point deeper inside it (those would be hidden
    behind the object) and for each point in a ``window_margin`` band around it
    (an object stands in free space).
    """
    yaws = np.arange(config.window_yaws) * (np.pi / config.window_yaws)
    if config.window_heading is not None:  # a tracked object's re-fit: near its heading only
        off = np.abs((yaws - config.window_heading[0] + np.pi / 2) % np.pi - np.pi / 2)
        if np.any(off <= config.window_heading[1]):
            yaws = yaws[off <= config.window_heading[1]]
    half = np.asarray(size) / 2
    offs_l = np.arange(-half[0], half[0] + 1e-9, config.window_step)
    offs_w = np.arange(-half[1], half[1] + 1e-9, config.window_step)
    rel_all = xyz[:, :2] - seed[:2]
    rel = rel_all[:: max(1, len(rel_all) // config.window_points)]  # scoring needs no more points than this
    rel_sensor = np.asarray(sensor) - seed[:2]
    c, s = np.cos(yaws), np.sin(yaws)
    # Every heading at once: (Y, 2) the window's axes, each point's coordinate along them (Y, N), and
    # for each axis which points lie within each window's span (Y, O, N), on its skin (within
    # window_skin of the face turned to the sensor) and within window_margin of it.
    spans = []
    for k, (offs, axis) in enumerate(((offs_l, np.stack([c, s], axis=1)), (offs_w, np.stack([-s, c], axis=1)))):
        coord = axis @ rel.T  # (Y, N) along this axis
        sensor_at = axis @ rel_sensor  # (Y,)
        d = np.abs(coord[:, None, :] - offs[None, :, None])  # (Y, O, N): from each window centre
        inside = d <= half[k]
        # The face turned to the sensor along this axis (none when the sensor is level with the window).
        lo, hi = offs[None, :] - half[k], offs[None, :] + half[k]
        face = np.where(sensor_at[:, None] < lo, lo, np.where(sensor_at[:, None] > hi, hi, np.nan))  # (Y, O)
        spans.append((inside, inside & (np.abs(coord[:, None, :] - face[:, :, None]) <= config.window_skin),
                      d <= half[k] + config.window_margin))
    (in_u, skin_u, near_u), (in_v, skin_v, near_v) = spans
    # A footprint's face points are those on either axis's skin: skin_u @ in_v + (in_u - skin_u) @ skin_v
    # (Y, L, W) in one product; the hidden ones (inside, off both skins) and those in the band around
    # it add up to all within the grown footprint less the face points, so the score is
    # (1 + penalty) * face - penalty * grown.  Counts are whole numbers: float32 holds them exactly.
    count = np.float32
    face_points = (np.concatenate([skin_u, in_u & ~skin_u], axis=2).astype(count)
                   @ np.concatenate([in_v, skin_v], axis=2).astype(count).transpose(0, 2, 1))
    grown = near_u.astype(count) @ near_v.astype(count).transpose(0, 2, 1)
    score = (1.0 + config.window_penalty) * face_points - config.window_penalty * grown
    y, i, j = np.unravel_index(int(np.argmax(score)), score.shape)  # the first best, heading by heading
    yaw, cu, cv = yaws[y], offs_l[i], offs_w[j]
    axes = np.array([[math.cos(yaw), math.sin(yaw)], [-math.sin(yaw), math.cos(yaw)]])
    local = rel_all @ axes.T
    return (np.abs(local[:, 0] - cu) <= half[0]) & (np.abs(local[:, 1] - cv) <= half[1])
