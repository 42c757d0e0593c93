"""One-click's settings, every threshold in one place, and the size priors of the classes."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from latte.sensor import REFERENCE_SENSOR, SensorModel

# Median KITTI sizes (length, width, height) in metres, used to complete partial views.
SIZE_PRIORS: dict[str, tuple[float, float, float]] = {
    "Car": (3.9, 1.6, 1.56),
    "Van": (5.1, 1.9, 2.2),
    "Truck": (10.0, 2.6, 3.4),
    "Pedestrian": (0.8, 0.6, 1.73),
    "Person_sitting": (0.8, 0.6, 1.27),
    "Cyclist": (1.76, 0.6, 1.73),
    "Tram": (16.0, 2.5, 3.5),
}


class NoObjectError(ValueError):
    """The click found no object: ground, empty space, or too few points.

    ``oversized``: the cluster was refused for its size (more points or a wider span
    than an object has): a building, vegetation, or an object bigger than the limits.
    """

    def __init__(self, message: str, oversized: bool = False):
        super().__init__(message)
        self.oversized = oversized


@dataclass(frozen=True)
class OneClickConfig:
    """Clustering and box fitting settings (defaults measured on the KITTI object frames)."""

    eps: float = 0.15  # m: neighbourhood radius near the sensor, where points are dense
    eps_per_metre: float = 0.02  # the radius grows to this fraction of the range
    min_samples: int = 4  # neighbours (self included) that make a core point
    voxel: float = 0.05  # m (clustering metric): clusters grow over cells this big, each its points' centroid
    z_scale: float = 0.5  # heights count this much in the neighbourhood: beams are far apart vertically
    min_height_ratio: float = 0.75  # a cluster lower than this share of its prior's height gets the prior's
    merge_margin: float = 0.9  # m: a vehicle cluster this much over its prior has merged with clutter
    sparse_ratio: float = 0.6  # a vehicle cluster shorter than this share of its prior is a sparse view
    few_points: int = 15  # a cluster with fewer points is pooled with those around it like a sparse view
    gather_margin: float = 0.2  # m: a sparse view pools the points within its prior's diagonal plus this
    gather_min_height: float = 0.25  # m above the ground plane, so ground residue is not pooled
    # Both keep the best prior-sized footprint holding the click, searched over
    window_yaws: int = 36  # these headings,
    window_step: float = 0.2  # m, these positions,
    window_margin: float = 0.3  # m: scored by its face points less hidden ones and those in a band this wide,
    window_skin: float = 0.8  # m: how deep a visible face's points may lie (sloped rears, windscreens)
    window_penalty: float = 2.0  # each band or hidden point counting this much
    window_points: int = 500  # footprints are scored on an evenly strided sample this big at most
    # (yaw, within) rad: only the headings within `within` of `yaw` (mod pi) are tried; set by the
    # re-fit of a tracked object, which turns no further than that
    window_heading: tuple[float, float] | None = None
    # A cluster of fewer than heading_prior_points points shows no heading to read: where the frame's vehicle
    # boxes within heading_reach (m) of it, heading_min_boxes at least, share a direction (their spread at most
    # heading_spread rad, see heading.traffic_heading), its heading is searched within heading_within (rad) of
    # that direction and its length runs along it
    heading_prior_points: int = 40
    heading_reach: float = 30.0
    heading_min_boxes: int = 2
    heading_spread: float = 0.17  # 10 degrees
    heading_within: float = 0.26  # 15 degrees
    # Which way a vehicle faces (heading.facing): its roof's highest points (the top facing_top share of them)
    # lie behind its middle, a cabin or a trailer behind a bonnet or a cab, by facing_offset of its length at
    # least where facing_points or more points show it; else the road's way: on the ego road (axis within
    # 45 degrees of the sensor's x) traffic keeps to the traffic_side ("right" or "left"), so a vehicle more
    # than lane_half_width (m) over to the other side comes towards the sensor and one on this side goes along
    facing_points: int = 30
    facing_top: float = 0.2
    facing_offset: float = 0.05
    traffic_side: str = "right"
    lane_half_width: float = 1.75
    beyond_top: float = 0.5  # m: a vehicle pooled around a person-sized top stood on the ground goes on this
    #                          far past it where the top is its roof (policy._reaches_beyond)
    pick_radius: float = 0.6  # m: the click must be this close to a point
    snap_radius: float = 2.5  # m: a click on a stray point joins the nearest core point this close
    max_restarts: int = 4  # clusters too small to be objects tried before giving up
    min_points: int = 5  # smaller clusters are noise, not objects
    max_points: int = 40000  # more and the cluster is a building or vegetation (a tanker at 6 m has ~28000)
    max_extent: float = 20.0  # m: bigger clusters are buildings or vegetation (a bus is up to 18 m)
    yaw_steps: int = 90
    yaw_points: int = 600  # the yaw search runs on an evenly strided sample this big at most
    yaw_criterion: str = "both"  # "variance" (LATTE), "closeness" (Zhang), or "both": the tighter rectangle wins
    closeness_floor: float = 0.1  # m: distances below this count as on the face (noise)
    size_priors: dict[str, tuple[float, float, float]] = field(default_factory=lambda: dict(SIZE_PRIORS))
    vehicles: tuple[str, ...] = ("Car", "Van")  # classes whose prior repairs merged and sparse clusters
    # Which prior a cluster's observed extent (m) suggests, when no class is given (guess_shape_class):
    shape_min_height: float = 0.5  # lower clusters are kerbs and clutter: no prior
    shape_max_length: float = 6.0  # longer ones are trucks, buses, trams: too varied for a prior
    pedestrian_max_footprint: float = 1.2  # a pedestrian's footprint sides are at most this...
    pedestrian_min_height: float = 1.45  # ...and it is at least this tall (lower small clusters are vehicles in part)
    cyclist_length: tuple[float, float] = (1.2, 2.2)  # a cyclist is this long,
    cyclist_max_width: float = 0.8  # at most this wide,
    cyclist_min_height: float = 1.45  # and at least this tall, the rider over the middle only: the points
    cyclist_tall: float = 0.75  # rising to this share of its height span at most
    cyclist_max_tall: float = 0.6  # this share of its length (a van's rear, seen squarely, all of it;
    cyclist_low: float = 0.4  # and its points up to this share of its height too, a sign board's not)
    van_min_height: float = 1.85  # a vehicle whose body (see body_quantile) is this tall is a van, else a car,
    van_min_width: float = 1.9  # and so is one seen this wide (KITTI's cars are 1.6 +- 0.1 m) with its top
    van_min_body: float = 1.5  # van_min_height tall and its body at least this (a car is lower over most cells)
    truck_length: tuple[float, float] = (6.0, 18.0)  # a cluster this long (buses too: KITTI's Truck, up to 18 m)
    truck_min_height: float = 2.2  # and at least this tall is a truck; longer ones are walls and hedges
    truck_min_body: float = 2.6  # a shorter cluster whose body is this tall is a truck seen end-on
    truck_max_width: float = 3.2  # no truck is wider
    truck_width_end_on: float = 1.8  # a cluster at least this wide and truck_min_body tall is a truck's end
    # A shorter vehicle this long and wide whose height profile shows a cab and a cargo body apart
    # (see shape.cab_and_body) is a light truck, boxed as seen:
    cab_truck_length: float = 4.5  # m seen
    cab_truck_width: float = 2.2  # m seen (vans are 1.9-2.1)
    cab_gap_bin: float = 0.25  # m: the profile's stretches along the length (a cab stands 0.3-1 m off its body)
    cab_gap_points: int = 3  # a stretch with fewer points says nothing
    cab_part_height: float = 1.6  # m over the bottom: both parts at least this tall
    cab_gap_ratio: float = 0.5  # and the stretch between them lower than this share of the lower one
    line_gap: float = 1.5  # m: a long vehicle's parts in line (tractor, trailer) join across gaps this wide...
    line_margin: float = 0.15  # m: ...when within its width and height plus this,
    line_min_height: float = 0.75  # and at least this share of its height (or cut by the highest beam)
    body_cell: float = 0.4  # m: the height profile's bird's-eye cells
    body_quantile: float = 0.7  # the body's height: this quantile of the cells' tops (a pole or a fence
    #                            beside a car makes a few cells tall, not the car a van)
    keeps_length: tuple[str, ...] = ("Truck", "Tram")  # classes too varied for a length prior: a length
    #                            seen at least the class's shortest (truck_length[0]) is kept as seen
    keeps_footprint: tuple[str, ...] = ("Pedestrian",)  # seen with footprint_min_points, the footprint is the
    footprint_min_points: int = 30  # points' own, each side at least footprint_min_side (KITTI's two
    footprint_min_side: float = 0.45  # m  pedestrians thinned to 35-55 points: BEV 0.51-0.75, the prior's 0.49-0.67)
    # ...and where fewer than person_faces_share of those points lie within person_face (m) of the
    # sides of the box the L-shape fit gives (a body, not a box's faces), the box runs along their
    # principal axis
    person_face: float = 0.05
    person_faces_share: float = 0.5
    # A backdrop merged with the clicked object (see backdrop.backdrop_line): a straight run of points
    # backdrop_tolerance (m) either side of a line, searched over backdrop_angles headings (the
    # backdrop_tries densest), holding backdrop_min_share of the cluster (and backdrop_min_points), with
    # backdrop_rest_share of the rest (at least backdrop_min_rest points) on the sensor's side, running
    # backdrop_overhang (m) past the rest at an end, and a strip backdrop_free (m) wide in front of it,
    # starting at most backdrop_reach (m) from it, free of the rest, is a fence or a wall behind it: it
    # and what lies beyond that strip's middle are left out
    backdrop_tolerance: float = 0.08
    backdrop_angles: int = 90
    backdrop_tries: int = 3
    backdrop_min_share: float = 0.2
    backdrop_min_points: int = 12
    backdrop_rest_share: float = 0.9
    backdrop_min_rest: int = 10
    backdrop_overhang: float = 0.5
    backdrop_free: float = 0.15
    backdrop_reach: float = 0.3
    top_cut_margin: float = 0.015  # rad: a top this near the frame's highest beam was cut by the sensor's
    #                            field of view (a truck near the sensor): the height is at least the prior's
    min_object_top: float = 0.45  # m above the ground: a lower cluster is a kerb, ground residue or litter
    min_object_side: float = 0.25  # m: a cluster whose footprint spans less is a pole, a post or noise...
    min_object_height: float = 1.0  # ...unless this tall (a pole is refused by proposals, not by a click)
    # A car's or a van's width runs as far as its body: at most mirror_points (or mirror_share of its
    # points) standing out of what the points outside mirror_rise (m over the bottom) span, by at most
    # mirror_reach (m; more than mirror_tolerance), all mirror_inset (m) in from the ends, are side
    # mirrors (KITTI's boxes leave them out); with fewer than mirror_body_points outside that band
    # nothing is trimmed.
    mirror_classes: tuple[str, ...] = ("Car", "Van")
    mirror_rise: tuple[float, float] = (0.7, 1.35)
    mirror_reach: float = 0.3
    mirror_tolerance: float = 0.06
    mirror_points: int = 4
    mirror_share: float = 0.04
    mirror_body_points: int = 10
    mirror_inset: float = 0.6
    # Box completion (fit_box):
    ground_gap: float = 0.6  # m: a box's bottom reaches down to the ground from at most this above it
    # The ground under an object is the median height of the frame's ground points within a tenth of its
    # range (1 m at least, ground_radius at most) of it, where it has ground_min_points of them, else its
    # ground plane's: the planes span a range ring's quarter and miss the road under far traffic by up to
    # 0.4 m (raw reference bottoms: mean error 0.085 m -> 0.021; KITTI's labelled objects 0.068 -> 0.043)
    ground_radius: float = 3.0
    ground_min_points: int = 10
    min_box_side: float = 0.05  # m: no box side is thinner
    one_face_margin: float = 0.5  # m: a cluster no longer than the prior's width plus this shows one face only
    # A side shorter than its prior grows away from the sensor, unless the rays say otherwise (_growth_share):
    see_through_min_grow: float = 0.15  # m: less growth goes away from the sensor (not worth the rays)
    see_through_min: int = 3  # rays: fewer say nothing about a strip
    see_through_beyond: float = 0.5  # m: a ray ending this far past a strip went through it, this far short was
    #                              hidden from it
    see_through_clearance: float = 0.4  # m over the bottom: lower rays pass under a car
    see_through_inset: float = 0.1  # m: the strips' sides and top stay this far in (grazing rays)
    low_unseen: float = 0.8  # m: a cluster whose lowest point is this high over the ground shows no lower part:
    centred_top: tuple[str, ...] = ("Cyclist",)  # then these classes grow both ways (a rider is over the middle)
    broadside_view: float = 0.5  # an axis the line of sight meets at less than this cosine is seen broadside
    # The sensor the point counts above are set for (see for_sensor); None: the reference sensor's
    sensor: SensorModel | None = None


# The settings that count points to tell something from noise or to find a part of a known size (a
# mirror, a backdrop, the road around an object): set for the reference sensor (latte.sensor), they
# scale with another sensor's density (half the beams, half the points on a mirror).  The counts
# that say how much a shape must show before it is read (a class, a heading, a facing, a footprint:
# few_points, heading_prior_points, facing_points, footprint_min_points) stay: fewer points show
# less, whatever the sensor (scaling few_points too took KITTI's tuning cars seen through half the
# beams from BEV 0.766 to 0.657).
POINT_COUNTS = ("min_samples", "min_points", "mirror_points", "mirror_body_points", "backdrop_min_points",
                "backdrop_min_rest", "ground_min_points")


def for_sensor(config: OneClickConfig, sensor: SensorModel) -> OneClickConfig:
    """``config`` as the recording's ``sensor`` sees objects: its point counts scaled by the sensor's
    density and its clustering radius by how far apart its beams lie.  The same config again for the
    sensor it is already set for."""
    if config.sensor == sensor:
        return config
    was = config.sensor or REFERENCE_SENSOR
    counts = {name: sensor.points(round(getattr(config, name) / min(1.0, was.density)))
              for name in POINT_COUNTS}
    return replace(config, sensor=sensor, **counts)


DEFAULT_CONFIG = OneClickConfig()  # frozen: one shared default
