"""Which class a cluster's shape shows, from its extent and its height profile (a van's body, a
light truck's cab and cargo body apart, a top cut by the field of view)."""

from __future__ import annotations

import numpy as np

from latte.oneclick.config import DEFAULT_CONFIG, OneClickConfig


def guess_shape_class(length: float, width: float, height: float,
                      config: OneClickConfig = DEFAULT_CONFIG, body: float | None = None,
                      top_cut: bool = False, profile: tuple[float, float] | None = None) -> str | None:
    """Guess which size prior fits a cluster's observed extent (metres), or None for no prior.

    ``length`` and ``width`` are the longer and shorter footprint extents, ``height`` the
    top's above the bottom and ``body`` the height profile's (:func:`body_height`; the
    height when not given): a van is tall over most of its footprint, a car beside a pole
    or a fence only in a few cells.  ``top_cut``: the top is at the highest beam, so the
    object is taller than seen (a long one near the sensor is a truck or a bus).  ``profile``:
    how much of its length its tall and its low points span (:func:`spans`), which tells a
    cyclist (the rider over the middle only) from a vehicle's end seen squarely and a sign board;
    unchecked (a cyclist's) when not given.
    """
    c = config
    body = height if body is None else body
    if height < c.shape_min_height:
        return None
    if length > c.shape_max_length:
        lo, hi = c.truck_length
        if length <= hi and width <= c.truck_max_width and (body >= c.truck_min_height or top_cut):
            return "Truck"
        return None  # a wall, a hedge row, a building
    if length <= c.pedestrian_max_footprint and width <= c.pedestrian_max_footprint \
            and height >= c.pedestrian_min_height:
        return "Pedestrian"
    if c.cyclist_length[0] <= length <= c.cyclist_length[1] and width <= c.cyclist_max_width \
            and height >= c.cyclist_min_height:
        tall, low = (0.0, 1.0) if profile is None else profile
        if tall <= c.cyclist_max_tall:
            return "Cyclist"  # the rider over the middle of the bicycle only
        if low < c.cyclist_max_tall:
            return None  # tall all across but standing on a post: a sign board
        # As tall and as low all across: a vehicle's end seen squarely (a van's rear).
    if body >= c.truck_min_body and width >= c.truck_width_end_on:
        return "Truck"  # seen end-on: the length is hidden, the height and width are a truck's
    if body >= c.van_min_height:
        return "Van"
    # Wider than cars are, as tall as a van and not low in body: a van whose bonnet is long.
    wide_van = width >= c.van_min_width and height >= c.van_min_height and body >= c.van_min_body
    return "Van" if wide_van else "Car"


def spans(along: np.ndarray, rise: np.ndarray, height: float,
          config: OneClickConfig = DEFAULT_CONFIG) -> tuple[float, float]:
    """How much of a cluster's length (its points' ``along`` (N,), m) its tall points (rising over the
    bottom (N,) to ``cyclist_tall`` of its ``height``) span, and how much its low ones (up to
    ``cyclist_low`` of it) do.  A cyclist's rider is over the middle of the bicycle, whose wheels
    run its length; a van's rear, seen squarely, is tall and low all across; a sign board stands
    on a post."""
    span = float(np.ptp(along))
    out = []
    for part in (rise >= config.cyclist_tall * height, rise <= config.cyclist_low * height):
        out.append(float(np.ptp(along[part])) / span if part.any() and span > 0 else 1.0)
    return out[0], out[1]


def shows_top_only(shape: str | None, lowest: float, ground_z: float,
                   config: OneClickConfig = DEFAULT_CONFIG) -> bool:
    """Whether a cluster fitted as ``shape``, whose lowest point is at ``lowest`` over ground at
    ``ground_z`` (m), shows only the top of an object whose top stands over its middle (a rider
    whose bicycle a parked car hides): its points are no face, the box is centred on them."""
    return shape in config.centred_top and lowest - ground_z > config.low_unseen


def cab_and_body(along: np.ndarray, rise: np.ndarray, config: OneClickConfig = DEFAULT_CONFIG) -> bool:
    """Whether a vehicle's height profile along its length (points' ``along`` (N,), m, and ``rise``
    over the bottom (N,)) shows two tall parts apart, a cab and a cargo body: a stretch
    (``cab_gap_bin`` long) between two parts at least ``cab_part_height`` tall whose top is below
    ``cab_gap_ratio`` of the lower part's.  A van's roof runs on, a car's cabin is one part."""
    bins = np.floor((along - along.min()) / config.cab_gap_bin).astype(np.int64)
    counts = np.bincount(bins)
    tops = np.full(len(counts), -np.inf)
    np.maximum.at(tops, bins, rise)
    tops[counts == 0] = np.nan  # a stretch without points says nothing
    for k in np.flatnonzero(counts >= config.cab_gap_points):
        before, after = tops[:k], tops[k + 1:]
        if not (np.isfinite(before).any() and np.isfinite(after).any()):
            continue
        part = min(np.nanmax(before), np.nanmax(after))
        if part >= config.cab_part_height and tops[k] < config.cab_gap_ratio * part:
            return True
    return False


def cell_tops(xy: np.ndarray, z: np.ndarray, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """The highest ``z`` of each occupied ``cell``-sized bird's-eye cell of (N, 2) ``xy``, and each
    point's cell: ``(tops (C,), cell of each point (N,))``."""
    cells = np.floor(xy / cell).astype(np.int64)
    cells -= cells.min(axis=0)
    _, of = np.unique(cells[:, 0] * (int(cells[:, 1].max()) + 1) + cells[:, 1], return_inverse=True)
    tops = np.full(int(of.max()) + 1, -np.inf)
    np.maximum.at(tops, of, z)
    return tops, of


def body_height(local: np.ndarray, bottom: float, config: OneClickConfig = DEFAULT_CONFIG) -> float:
    """The height of a cluster's body above ``bottom``: the ``body_quantile`` of its bird's-eye
    cells' tops, from (N, 3) points in the box's axes (any rotation of the footprint works)."""
    tops, _ = cell_tops(local[:, :2], local[:, 2], config.body_cell)
    return float(np.quantile(tops, config.body_quantile) - bottom)


def reaches_top_beam(xyz: np.ndarray, top_elevation: float | None, config: OneClickConfig = DEFAULT_CONFIG) -> bool:
    """Whether any of (N, 3) points lies at the frame's highest beam (``top_elevation``, rad), so the
    field of view cut the object's top.  Any point, not only the highest: alongside a long vehicle
    the highest point is its far end's, below that beam, and the near end's top is at it."""
    if top_elevation is None or len(xyz) == 0:
        return False
    elevation = np.arctan2(xyz[:, 2], np.hypot(xyz[:, 0], xyz[:, 1]))
    return float(elevation.max()) >= top_elevation - config.top_cut_margin
