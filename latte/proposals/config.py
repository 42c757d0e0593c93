"""Whole-frame proposals' settings, and what a proposal is."""

from __future__ import annotations

from dataclasses import dataclass, replace

from latte.geometry import Box3D
from latte.sensor import REFERENCE_SENSOR, SensorModel

# A proposal scored this much is sure: the page shows it as such, the effort benches count it as
# right when it is, and one-click takes the traffic's way from it (latte.provenance)
SURE_SCORE = 0.5


@dataclass(frozen=True)
class ProposalConfig:
    """Settings of whole-frame proposals (metres unless said)."""

    max_range: float = 60.0  # objects farther than this are not proposed
    cell: float = 0.25  # bird's-eye grid cell: connected occupied cells are one object
    min_height: float = 0.2  # points lower than this above the ground take no part (kerbs, ground residue)
    max_height: float = 4.0  # ...nor higher ones (canopies, bridges, signs)
    min_points: int = 12  # smaller groups are noise
    min_mask_points: int = 8  # an instance with fewer points proposes no box
    max_extent: float = 20.0  # groups longer than this are buildings or hedges
    # Objects stand on the ground: a shape whose lowest point lies this far (m) over the ground under
    # it, with nothing nearer hiding what is below, hangs over it (a canopy, an awning, a sign)
    max_float: float = 1.0
    # Far away the beams spread and a vehicle's points come apart (a car's bumper and its boot lid 0.4 m
    # apart at 35 m): groups from join_from m out whose gap along the line of sight is at most join_per_metre
    # of their range (and at most a cell across it) are one where together they are no bigger than
    # join_size (length, width: a van's footprint)
    join_from: float = 15.0
    join_per_metre: float = 0.015
    join_size: tuple[float, float] = (5.4, 2.2)
    max_length_ratio: float = 1.6  # a box longer than its class's prior by this factor is not that class...
    max_length_margin: float = 2.0  # ...plus this margin
    min_mask_score: float = 0.3  # instances scored lower propose nothing
    # A proposal scored lower is no object (a bush, a kerb stone, a piece of a wall: 70 of the 105
    # false proposals in the real frames' camera view, against 2 of the 34 right ones, cars of 16-18 points)
    min_score: float = 0.02
    # Shape proposals' scores blended with a model fitted on labelled real frames (latte.proposals.learned);
    # off: the rules' scores alone
    learned_score: bool = True
    known_score: float = SURE_SCORE  # well-seen vehicles scored this much tell sparse groups the traffic's way
    overlap_iou: float = 0.3  # a shape proposal overlapping a mask proposal this much (BEV) is the same object,
    #                           and so is one overlapping a bigger group's (more points) shape proposal,
    part_share: float = 0.5  # or one with this share of its points in such a proposal's box grown by
    part_margin: float = 0.1  # this (m): a piece of that object
    full_points: int = 60  # a proposal with this many points is as sure as its shape allows
    sparse_floor: float = 0.2  # ...one with a handful of points this share of it
    people: tuple[str, ...] = ("Pedestrian", "Cyclist")
    small_shape: float = 0.7  # points alone cannot tell people from a post or a bush of their size: their
    #                           shape scores are worth this much
    # People's heights vary little (KITTI's pedestrians 1.76 +- 0.11 m): a pedestrian's or a cyclist's box
    # taller than its prior scores exp(-(log excess / person_height_spread)^2 / 2) of its shape score (a
    # box seen shorter is a sparse view, its top and feet between beams); posts and trunks are taller
    person_height_spread: float = 0.1
    truck_length: tuple[float, float] = (6.0, 18.0)  # a group this long (buses too),
    truck_max_width: float = 3.2  # at most this wide as seen (side-on a truck shows little of its width)
    truck_width_trim: float = 0.5  # % of the points at each side left out of that width (mirrors, strays)
    truck_min_height: float = 2.2  # and this tall (or cut by the highest beam) is a truck: one-click's size
    #                                guess stops at 6 m
    pedestrian_min_side: float = 0.3  # a pedestrian's points span at least this (poles span less)
    pedestrian_max_height: float = 2.2  # and rise at most this (poles and posts rise more)
    skin: float = 0.25  # an object's points lie this near its faces turned to the sensor...
    top_cell: float = 0.3  # m: the bird's-eye cells whose top points are on the upper surface
    solid_share: tuple[float, float] = (0.4, 0.8)  # ...this share of them scores 0 .. 1 (vegetation is hollow)
    ring: tuple[float, float] = (0.2, 0.8)  # an object stands in free space: points in this band around its box
    above: tuple[float, float] = (0.15, 1.0)  # m over its top: points there count as in the band (a trunk)
    ring_share: float = 0.3  # (m outside its sides) as many as this share of its own points score 0 (a piece of
    #                          a wall or a hedge row the grid cut off; the structure goes on beside it)
    smooth_is_solid: tuple[str, ...] = ("Truck", "Tram")  # classes whose smooth surface counts as solid (see propose)
    # A vehicle's panels are smooth along each beam's scan line, leaves and twigs are not: the median
    # jump of a point's range off the mean of its two neighbours on the scan line (at most scan_step
    # azimuth steps apart, and scan_ring beam steps in elevation: the same beam) scores 1 up to rough[0]
    # (m) and 0 from rough[1] (range noise alone makes about a centimetre); fewer than rough_samples
    # such points tell nothing.  (Real KITTI: most vehicles 1-2.5 cm, a few far ones up to 5; hedges 6-22 cm.)
    scan_step: float = 1.4
    scan_ring: float = 0.4
    rough: tuple[float, float] = (0.05, 0.10)
    rough_samples: int = 8
    rough_probes: int = 300  # points of a group whose jumps are measured, evenly strided
    # The sensor the point counts (PROPOSAL_POINT_COUNTS) are set for, and whose beams' angles the
    # height and smoothness scores read; the reference sensor's by default (see for_sensor)
    sensor: SensorModel = REFERENCE_SENSOR

    def for_sensor(self, sensor: SensorModel) -> ProposalConfig:
        """These settings as the recording's ``sensor`` sees objects (its density scales the point
        counts); the same settings again for the sensor they are set for."""
        if sensor == self.sensor:
            return self
        was = min(1.0, self.sensor.density)
        return replace(self, sensor=sensor, **{name: sensor.points(round(getattr(self, name) / was))
                                               for name in PROPOSAL_POINT_COUNTS})


# Noise floors, and the count that makes a proposal well seen (its faces covered: half the points
# through half the beams; scaled, the synthetic scenes seen by 32 beams got 34 sure proposals, not 31)
PROPOSAL_POINT_COUNTS = ("min_points", "min_mask_points", "full_points")


@dataclass(frozen=True)
class Proposal:
    """A proposed ``box`` of class ``label`` with ``score`` in [0, 1], from ``source`` ("masks" or "shape"),
    fitted to ``points`` frame points; ``rule_score``: the rules' own score where the score was
    learned (latte.proposals.learned), else None (the score is the rules')."""

    box: Box3D
    label: str
    score: float
    source: str
    points: int
    rule_score: float | None = None


DEFAULT_PROPOSALS = ProposalConfig()  # frozen: one shared default
