"""The sensor a recording was made with, measured from its scans instead of assumed.

A spinning LiDAR's scan shows its own geometry: the beams' elevation angles are the peaks of
the points' elevation histogram, the azimuth step is the angle between a beam's neighbouring
returns, and the height it is mounted at is the ground plane's distance under the origin.
:func:`measure_sensor` reads those from a scan; every setting that describes the sensor
(how far apart neighbouring returns lie at a range, how many points an object shows) is
derived from the :class:`SensorModel` it gives, not written down for one sensor.

:func:`scan_rings` numbers the rings of a scan stored ring after ring (KITTI's ``.bin``
layout); the benches and tests use it to see a frame as a sensor with fewer beams would.
"""

from __future__ import annotations

import datetime
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

# The sensor the defaults were measured on (KITTI's Velodyne HDL-64E, as :func:`measure_sensor`
# reads its scans: the median over the 14 KITTI object frames, each within 10 % of it).  Settings
# that count points scale by how much denser or sparser another sensor samples a surface.
REFERENCE_VERTICAL_STEP = math.radians(0.37)
REFERENCE_AZIMUTH_STEP = math.radians(0.177)


@dataclass(frozen=True)
class SensorModel:
    """What a recording's scans say of its sensor (angles in radians).

    ``vertical_step``: the median angle between neighbouring beams where they hit things;
    ``azimuth_step``: the median angle between a beam's neighbouring returns; ``top_elevation``:
    the highest beam's elevation (a top seen there may be cut by the field of view).
    """

    vertical_step: float
    azimuth_step: float
    top_elevation: float | None

    @property
    def raw_density(self) -> float:
        """Points this sensor puts on a surface per point the reference sensor puts there."""
        return (REFERENCE_VERTICAL_STEP * REFERENCE_AZIMUTH_STEP) / (self.vertical_step * self.azimuth_step)

    @property
    def density(self) -> float:
        """:attr:`raw_density` in half-octave steps (1, 0.71, 0.5, ...): 1 for an HDL-64E, 0.5 seen
        through every second ring.  The settings derived from it stay put under the few per cent
        one scan's measurement differs from another's."""
        return _half_octave(self.raw_density)

    @property
    def spread(self) -> float:
        """How much farther apart than the reference's this sensor's neighbouring beams are (1 for
        an HDL-64E; a sensor with denser beams counts as 1)."""
        return max(1.0, _half_octave(self.vertical_step / REFERENCE_VERTICAL_STEP))

    def points(self, reference_count: int, least: int = 3) -> int:
        """A point count set for the reference sensor, as this sensor sees it (never more: a denser
        sensor shows everything the reference shows)."""
        return max(min(least, reference_count), int(round(reference_count * min(1.0, self.density))))

    def to_json(self) -> dict:
        return {"vertical_step_deg": round(math.degrees(self.vertical_step), 3),
                "azimuth_step_deg": round(math.degrees(self.azimuth_step), 3),
                "top_elevation_deg": None if self.top_elevation is None else round(math.degrees(self.top_elevation), 2),
                "density": round(self.raw_density, 3)}


def _half_octave(ratio: float) -> float:
    return float(2.0 ** (round(2.0 * math.log2(ratio)) / 2.0))


REFERENCE_SENSOR = SensorModel(REFERENCE_VERTICAL_STEP, REFERENCE_AZIMUTH_STEP, None)


def measure_sensor(points: np.ndarray, tree: cKDTree | None = None, probes: int = 1000) -> SensorModel:
    """The :class:`SensorModel` of the sensor that took the (N, 3+) ``points`` (in its own frame;
    ``tree``: a KD-tree of them, where one is built already).

    Measured on up to ``probes`` returns between 4 and 40 m, evenly strided, and their 24 nearest
    neighbours: the azimuth step is the median of the smallest azimuth difference to a neighbour
    level with it (along its beam), the vertical step the median of the smallest elevation
    difference to a neighbour straight above or below it (within half an azimuth step).  The
    reference's steps stand in where too few returns say.
    """
    xyz = np.asarray(points[:, :3], dtype=np.float64)
    r = np.hypot(xyz[:, 0], xyz[:, 1])
    elevation = np.arctan2(xyz[:, 2], r)
    azimuth = np.arctan2(xyz[:, 1], xyz[:, 0])
    far = r > 2.0
    top = float(np.percentile(elevation[far], 99.9)) if far.any() else None
    if tree is None:
        # Without a tree of the whole scan, one of the points in eight wedges of it (8 degrees
        # each, a sixth of the points) does: the probes lie 2 degrees inside them, their
        # neighbours (a few returns and beams away) all in the wedge.
        wedge = np.abs(np.remainder(azimuth + math.radians(4.0), math.pi / 4) - math.radians(4.0))
        inside = np.flatnonzero(wedge <= math.radians(4.0))
        probe = inside[(wedge[inside] <= math.radians(2.0)) & (r[inside] > 4.0) & (r[inside] < 40.0)]
        tree, local = cKDTree(xyz[inside], balanced_tree=False, compact_nodes=False), inside
    else:
        probe, local = np.flatnonzero((r > 4.0) & (r < 40.0)), None
    if len(probe) < 100:
        return SensorModel(REFERENCE_VERTICAL_STEP, REFERENCE_AZIMUTH_STEP, top)
    probe = probe[:: max(1, len(probe) // probes)]
    _, near = tree.query(xyz[probe], k=24)
    if local is not None:  # positions in the wedges' points -> in the scan's
        near = np.where(near < len(local), local[np.minimum(near, len(local) - 1)], len(xyz))
    valid = near < len(xyz)  # fewer than k points: the query pads with the tree's size
    near = np.where(valid, near, 0)
    d_azimuth = np.abs(np.remainder(azimuth[near] - azimuth[probe, None] + math.pi, 2 * math.pi) - math.pi)
    d_elevation = np.abs(elevation[near] - elevation[probe, None])
    # Along the beam: the nearest return in azimuth that lies level with it
    along = valid & (d_azimuth > 1e-5) & (d_elevation < 0.5 * d_azimuth)
    step = np.where(along, d_azimuth, np.inf).min(axis=1)
    step = step[np.isfinite(step)]
    if len(step) < 50:
        return SensorModel(REFERENCE_VERTICAL_STEP, REFERENCE_AZIMUTH_STEP, top)
    azimuth_step = float(np.median(step))
    # Across the beams: the nearest return in elevation straight above or below it
    straight = valid & (d_azimuth < 0.5 * azimuth_step) & (d_elevation > 0.25 * azimuth_step)
    step = np.where(straight, d_elevation, np.inf).min(axis=1)
    step = step[np.isfinite(step)]
    vertical_step = float(np.median(step)) if len(step) >= 50 else REFERENCE_VERTICAL_STEP
    return SensorModel(vertical_step, azimuth_step, top)


def frame_period(root: Path) -> tuple[float, Path] | None:
    """The median time (s) between a recording's scans and the file that says it: KITTI raw's
    ``velodyne_points/timestamps.txt`` in the recording's folder (one ``YYYY-MM-DD HH:MM:SS.f`` line
    a scan); None where there is none, or it says nothing plausible (under two times, a period
    outside 5 ms - 2 s)."""
    path = Path(root) / "velodyne_points" / "timestamps.txt"
    try:
        lines = [line.strip() for line in path.read_text().splitlines() if line.strip()]
    except (OSError, UnicodeDecodeError):
        return None
    times = []
    for line in lines:
        day, _, clock = line.partition(" ")
        try:
            whole, _, fraction = clock.partition(".")
            stamp = datetime.datetime.fromisoformat(f"{day} {whole}")
        except ValueError:
            return None
        times.append(stamp.timestamp() + (float(f"0.{fraction}") if fraction.isdigit() else 0.0))
    steps = np.diff(times)
    if len(steps) < 1:
        return None
    period = float(np.median(steps))
    return (period, path) if 0.005 <= period <= 2.0 else None


def scan_rings(points: np.ndarray) -> np.ndarray | None:
    """The ring number (N,) of each point of a scan stored ring after ring, each ring's azimuth
    rising from straight ahead all the way round (KITTI's ``.bin`` layout: a ring starts where the
    azimuth, seen from behind the sensor, wraps); None where the points are not stored so (fewer
    than 8 or more than 256 rings)."""
    if len(points) < 100:
        return None
    behind = np.arctan2(-points[:, 1], -points[:, 0])  # -pi at the front ... the ring's start
    starts = np.flatnonzero(np.diff(behind) < -math.pi) + 1
    if not 8 <= len(starts) + 1 <= 256:
        return None
    ring = np.zeros(len(points), dtype=np.int64)
    ring[starts] = 1
    return np.cumsum(ring)


def every_other_ring(points: np.ndarray) -> np.ndarray:
    """The scan as a sensor with half the beams would take it: every second ring kept (the
    rings numbered by :func:`scan_rings`).  Raises ValueError for a scan not stored ring by ring."""
    ring = scan_rings(points)
    if ring is None:
        raise ValueError("the scan is not stored ring after ring: its rings cannot be told apart")
    return points[ring % 2 == 0]
