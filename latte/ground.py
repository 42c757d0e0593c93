"""Ground removal: the seed's iterative covariance/SVD plane fit, per range segment.

The seed's algorithm, vectorised: take the points below the mean height as the
first sample, fit a plane through the sample (its normal is the singular vector
of the smallest singular value of the sample's covariance), re-sample the points
within a distance threshold of that plane, and repeat until the plane stops
changing or ``max_iterations`` is reached.  The ground is modelled "as a segment
of planes": after one plane for the whole scan, each range ring x azimuth sector
fits its own plane, starting from the points near the global one, so sloped and
uneven roads keep a tight threshold.  A street lined with parked cars, walls and trees
lifts the points below the mean height off the road (on Argoverse's sweeps the global
plane lay 1.1-1.2 m up, a sector's on a canopy 2 m up): where the seed's global plane lies
more than ``max_offset`` over the one a plane through the innermost ring's lowest points
gives, the ground starts from the points a little above each sector's lowest instead
(Patchwork's "lowest point representative"), in 16 sectors a ring (``GroundConfig.seed_points``
forces the lowest start).  The seed's start stays the rule elsewhere: on KITTI's scans the two
agree within 5 cm, and one-click's boxes on the raw drive do not survive the lowest start's few
centimetres of difference (measured in ``bench/ground_quality.py``, see its docstring).  A
segment whose plane is too steep, too far
from the global plane or too sparsely supported falls back to the global plane.
All segments iterate together, and both the iteration and the per-point height are
compiled (:mod:`latte.ground_kernels`): the normal is the eigenvector of the smallest
eigenvalue of each segment's covariance (for a symmetric positive semi-definite matrix
the same vector the seed's SVD gives).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from latte import ground_kernels


@dataclass(frozen=True)
class GroundConfig:
    """Ground removal settings; :data:`SEED_GROUND_CONFIG` holds the seed's own values."""

    fit_threshold: float = 0.25  # m: points this close to a plane are re-sampled for its next fit
    ground_threshold: float = 0.15  # m: points lower than this above their plane are ground
    max_iterations: int = 25
    tolerance: float = 1e-2  # stop when no plane's normal or offset moves more than this
    ring_edges: tuple[float, ...] = (10.0, 20.0, 30.0, 45.0)  # m, xy range boundaries between rings
    sectors: int = 4  # azimuth sectors per ring
    max_tilt_deg: float = 8.0  # steeper segment planes are rejected (walls, car sides, a tanker's flank;
    #                           roads are rarely steeper than 10 % = 5.7 degrees)
    max_offset: float = 0.6  # m: a ring's plane this far from the one inside it is rejected
    min_segment_points: int = 30  # fewer supporting points and the segment uses the global plane
    max_fit_points: int = 4000  # planes are fitted on an evenly strided sample this big at most
    # The first sample: the seed's own start where seed_points is 0 (the points below a sector's mean
    # height); else the points at most seed_height over the mean height of a sector's seed_points lowest
    # (see the module's docstring and bench/ground_quality.py).  The seed's start is checked against
    # lowest_points' (0: not checked) and gives way to it where its plane lies on the street's sides.
    seed_points: int = 0
    seed_height: float = 0.4
    lowest_points: int = 20  # Patchwork's number of lowest points
    # ...and where it gives way, the sectors a ring has (a street's sides are seldom alike all round:
    # on Argoverse's tuning sweep |plane - label bottom| median / p90 0.145 / 0.376 m with 4, 0.076 /
    # 0.140 with 16)
    lowest_sectors: int = 16

    def __post_init__(self) -> None:
        if self.sectors < 1 or self.max_iterations < 1:
            raise ValueError(f"sectors and max_iterations must be >= 1, got {self.sectors}, {self.max_iterations}")
        if self.n_segments > 255:
            raise ValueError(f"at most 255 ground segments, got {self.n_segments}")
        if list(self.ring_edges) != sorted(self.ring_edges):
            raise ValueError(f"ring_edges must increase, got {self.ring_edges}")

    @property
    def n_segments(self) -> int:
        return (len(self.ring_edges) + 1) * self.sectors


# The seed's values: one plane, 25 iterations, 0.5 m for re-sampling and removal.
SEED_GROUND_CONFIG = GroundConfig(
    fit_threshold=0.5, ground_threshold=0.5, tolerance=0.0, ring_edges=(), sectors=1,
    max_tilt_deg=90.0, max_offset=math.inf, min_segment_points=3, max_fit_points=10**9,
)


@dataclass(frozen=True, eq=False)
class GroundModel:
    """Fitted ground planes ``n . p + d = 0`` (unit normals pointing up), one per segment.

    ``coefficients`` is (S, 4) float64 ``[nx, ny, nz, d]``; ``fitted`` (S,) says
    which segments have a plane of their own (the rest hold the global plane).
    """

    config: GroundConfig
    coefficients: np.ndarray
    fitted: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))

    def segment_of(self, xy: np.ndarray) -> np.ndarray:
        """Return the segment index (N,) uint8 of each (N, 2+) LiDAR-frame position."""
        return self._segment(xy[:, 0], xy[:, 1])

    def _segment(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        out = np.empty(len(x), dtype=np.uint8)
        ground_kernels.segment_ids(x, y, self._edges, self.config.sectors, out)
        return out

    @property
    def _edges(self) -> np.ndarray:
        return np.asarray(self.config.ring_edges, dtype=np.float64)

    def height(self, xyz: np.ndarray) -> np.ndarray:
        """Return each (N, 3+) point's signed height (N,) above its segment's plane (dtype of xyz)."""
        dtype = xyz.dtype if xyz.dtype in (np.float32, np.float64) else np.float64
        xyz = np.asarray(xyz, dtype=dtype)
        out = np.empty(len(xyz), dtype=dtype)
        ground_kernels.heights(xyz, self.coefficients.astype(dtype), self._edges, self.config.sectors, out)
        return out

    def ground_z(self, xy: np.ndarray) -> np.ndarray:
        """Return the ground's z (N,) under (N, 2+) LiDAR-frame positions (float64)."""
        xy = np.asarray(xy, dtype=np.float64)
        coef = self.coefficients[self.segment_of(xy)]
        return -(coef[:, 0] * xy[:, 0] + coef[:, 1] * xy[:, 1] + coef[:, 3]) / coef[:, 2]


def fit_planes(
    xyz: np.ndarray, segment: np.ndarray, n_segments: int, sample: np.ndarray, config: GroundConfig
) -> tuple[np.ndarray, np.ndarray]:
    """Fit one plane per segment by the seed's iteration, all segments at once.

    ``xyz`` (N, 3) float64 points, ``segment`` (N,) ids in [0, n_segments), ``sample``
    (N,) bool initial sample.  Returns (S, 4) coefficients ``[n, d]`` (NaN where a
    segment never had 3 sample points) and the (S,) support count of the last sample.
    """
    return ground_kernels.fit_planes(
        np.ascontiguousarray(xyz, dtype=np.float64), np.asarray(segment, dtype=np.intp), int(n_segments),
        np.asarray(sample, dtype=np.bool_), config.max_iterations, config.tolerance, config.fit_threshold)


def fit_ground(points: np.ndarray, config: GroundConfig = GroundConfig()) -> GroundModel:
    """Fit the ground planes of an (N, 3+) LiDAR-frame scan.

    The global plane comes from the seed's iteration on the whole scan (or, where that plane
    floats over the innermost ring's lowest points' by more than ``max_offset``, from those:
    then every sector starts from its lowest points, ``lowest_sectors`` a ring); it is the
    fallback of the innermost ring, whose sectors start as the seed does (points
    below their mean height).  Rings are then fitted from the sensor outward,
    every sector starting from the points near the plane of the same sector one
    ring in: the ground is continuous, so a road that falls or climbs away is
    followed step by step.
    """
    step = max(1, len(points) // config.max_fit_points)
    xyz = np.asarray(points[::step, :3], dtype=np.float64)
    n_seg = config.n_segments
    flat = np.array([[0.0, 0.0, 1.0, -(float(xyz[:, 2].min()) if len(xyz) else 0.0)]])
    if len(xyz) < 3:
        return GroundModel(config, np.repeat(flat, n_seg, axis=0), np.zeros(n_seg, bool))
    coarse = xyz[::4] if len(xyz) >= 4 * config.min_segment_points else xyz  # one plane needs fewer
    global_coef = _global_plane(coarse, config)
    if not config.seed_points and config.lowest_points and config.ring_edges:
        # Ground is the lowest surface: where the seed's plane lies more than max_offset over the one
        # the lowest points around the sensor give, it rests on what lines the street (Argoverse's
        # sweeps: 1.1-1.2 m up, on parked cars and canopies; every KITTI scan and synthetic scene
        # within 5 cm), and the whole ground starts from the lowest points instead.
        lowest = _global_plane(coarse, replace(config, seed_points=config.lowest_points))
        if _z_at_sensor(global_coef) - _z_at_sensor(lowest) > config.max_offset:
            config = replace(config, seed_points=config.lowest_points, sectors=config.lowest_sectors)
            global_coef, n_seg = lowest, config.n_segments
    min_nz = math.cos(math.radians(config.max_tilt_deg))
    if not np.isfinite(global_coef).all() or global_coef[0, 2] < max(min_nz, math.cos(math.radians(45.0))):
        # No plane, or one steeper than ground can be (a scan of a wall alone; steeper than 45 degrees
        # is no ground whatever max_tilt_deg allows the segments): level ground under the lowest point.
        global_coef = flat
    if n_seg == 1:
        return GroundModel(config, global_coef, np.ones(1, bool))
    coef = np.repeat(global_coef, n_seg, axis=0)
    fitted = np.zeros(n_seg, dtype=bool)
    segment = GroundModel(config, coef).segment_of(xyz).astype(np.intp)
    sectors = config.sectors
    for ring in range(len(config.ring_edges) + 1):
        first = ring * sectors
        in_ring = (segment >= first) & (segment < first + sectors)
        pts, local = xyz[in_ring], segment[in_ring] - first
        inner = coef[first - sectors:first] if ring else np.repeat(global_coef, sectors, axis=0)
        if ring == 0:
            # Each sector's low points: below its mean height (the seed's start), or a little over its
            # lowest, their heights taken over the global plane (a road sloping away)
            height = _height_rows(inner[local], pts) if config.seed_points else pts[:, 2]
            sample = _first_sample(height, local, sectors, config)
        else:
            # Ground is the lowest surface: below the inner plane counts, above only a little.
            h_inner = _height_rows(inner[local], pts)
            sample = (h_inner > -config.max_offset) & (h_inner < config.fit_threshold)
        ring_coef, support = fit_planes(pts, local, sectors, sample, config)
        ok = np.isfinite(ring_coef).all(axis=1) & (support >= config.min_segment_points)
        ok &= ring_coef[:, 2] >= min_nz
        # The new plane must stay near the inner one over the ring's own points.
        safe = np.where(ok[:, None], ring_coef, inner)
        dz = np.abs(_z_rows(safe[local], pts) - _z_rows(inner[local], pts))
        counts = np.bincount(local, minlength=sectors)
        mean_dz = np.bincount(local, dz, minlength=sectors) / np.maximum(counts, 1)
        if ring:
            ok &= mean_dz <= config.max_offset
        elif config.seed_points:
            # The road the sensor stands on runs on as the global plane (its lowest points') does: a
            # sector's plane tilted away from it (a ditch; a kerb and the pavement beyond) parts from
            # it by the ring's edge.  (The seed's global plane, from below the scan's mean height,
            # may be worse than a sector's own.)
            max_dz = np.zeros(sectors)
            np.maximum.at(max_dz, local, dz)
            ok &= max_dz <= config.max_offset
        coef[first:first + sectors] = np.where(ok[:, None], ring_coef, inner)
        fitted[first:first + sectors] = ok
    return GroundModel(config, coef, fitted)


def _global_plane(coarse: np.ndarray, config: GroundConfig) -> np.ndarray:
    """The (1, 4) plane of the seed's iteration over (K, 3) points, from the first sample
    :func:`_first_sample` takes (from the lowest points: of the innermost ring, the road the sensor
    stands on, where it has enough); NaN where it found none."""
    if config.seed_points and config.ring_edges:
        inside = coarse[np.hypot(coarse[:, 0], coarse[:, 1]) < config.ring_edges[0]]
        coarse = inside if len(inside) >= config.min_segment_points else coarse
    start = _first_sample(coarse[:, 2], np.zeros(len(coarse), np.intp), 1, config)
    return fit_planes(coarse, np.zeros(len(coarse), np.intp), 1, start, config)[0]


def _z_at_sensor(coef: np.ndarray) -> float:
    """The z of (1, 4) plane ``coef`` under the sensor (NaN where there is none: no comparison holds)."""
    return float(-coef[0, 3] / coef[0, 2]) if np.isfinite(coef).all() and coef[0, 2] > 0 else math.nan


def _first_sample(height: np.ndarray, segment: np.ndarray, n_segments: int, config: GroundConfig) -> np.ndarray:
    """The (N,) bool first sample of each segment's points of (N,) ``height``: those at most
    ``seed_height`` over the mean of the segment's ``seed_points`` lowest (below its mean height where
    ``seed_points`` is 0, the seed's start)."""
    counts = np.bincount(segment, minlength=n_segments)
    if not config.seed_points:
        return height < (np.bincount(segment, height, minlength=n_segments) / np.maximum(counts, 1))[segment]
    order = np.lexsort((height, segment))
    rank = np.empty(len(height), dtype=np.intp)
    rank[order] = np.arange(len(height)) - np.repeat(np.cumsum(counts) - counts, counts)
    low = rank < config.seed_points
    lowest = np.bincount(segment[low], height[low], minlength=n_segments) \
        / np.maximum(np.bincount(segment[low], minlength=n_segments), 1)
    return height <= lowest[segment] + config.seed_height


def _height_rows(c: np.ndarray, xyz: np.ndarray) -> np.ndarray:
    return c[:, 0] * xyz[:, 0] + c[:, 1] * xyz[:, 1] + c[:, 2] * xyz[:, 2] + c[:, 3]


def _z_rows(c: np.ndarray, xyz: np.ndarray) -> np.ndarray:
    return -(c[:, 0] * xyz[:, 0] + c[:, 1] * xyz[:, 1] + c[:, 3]) / c[:, 2]


def segment_ground(points: np.ndarray, config: GroundConfig = GroundConfig()) -> tuple[np.ndarray, GroundModel]:
    """Label the ground of an (N, 3+) LiDAR-frame scan.

    Returns an (N,) bool mask (True = ground: lower than ``ground_threshold`` above
    its segment's plane, so points below the plane count too) and the fitted model.
    """
    model = fit_ground(points, config)
    xyz = np.asarray(points[:, :3], dtype=np.float32)
    return model.height(xyz) < config.ground_threshold, model
