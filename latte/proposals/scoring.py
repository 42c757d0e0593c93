"""How much a group of points looks like an object: its size against its class's prior, how solid
and smooth its surface is, the free space around it, and the class its shape shows."""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from latte.geometry import Box3D, within
from latte.oneclick.backdrop import backdrop_line
from latte.oneclick.index import FrameIndex
from latte.oneclick.shape import cell_tops
from latte.proposals.config import ProposalConfig


def shape_score(box: Box3D, xyz: np.ndarray, label: str, priors: dict, config: ProposalConfig,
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
        # body apart (shape.cab_and_body); it is as big as a van.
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


def free_space(index: FrameIndex, box: Box3D, own: np.ndarray, config: ProposalConfig) -> float:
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


def smoothness(xyz: np.ndarray, config: ProposalConfig) -> float:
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


def shape_class(xyz: np.ndarray, box: Box3D, label: str | None, config: ProposalConfig,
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
