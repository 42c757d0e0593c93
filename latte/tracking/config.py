"""Tracking's settings: prediction, the re-fit's search, association and what a track keeps."""

from __future__ import annotations

from dataclasses import dataclass, field

from latte.oneclick import OneClickConfig
from latte.proposals.config import SURE_SCORE
from latte.tracking.kalman import KalmanConfig
from latte.tracking.register import RegisterConfig
from latte.tracking.slide import SlideConfig


@dataclass(frozen=True)
class TrackingConfig:
    """Propagation settings."""

    frame_period: float = 0.1  # s between frames (KITTI records at 10 Hz)
    history_frames: int = 5  # a track's filter is built from its boxes in this many earlier frames
    revive_frames: int = 10  # a track hidden in the frames since (no box there) is looked for this long
    stale_after: float = 0.15  # s: a track last seen longer ago searches as far as its filter's uncertainty
    search_margin: float = 0.5  # m: points this far outside the predicted box may seed the re-fit
    region_margin: float = 1.5  # m: the re-fit sees only the points within the prediction grown by this...
    max_refit_points: int = 4000  # ...evenly thinned to at most this many (thinner, a near car falls apart)
    refit_voxel: float = 0.1  # m: the re-fit's clusters grow over cells this big (see latte.oneclick.cluster)
    max_refit_shift: float = 1.5  # m: a re-fit farther than this from the prediction is not the object
    associate_distance: float = 2.0  # m: an existing box this near a prediction is that track
    duplicate_iou: float = 0.3  # BEV IoU: a box of another track on a prediction is the same object
    min_points: int = 5  # fewer points in and near the prediction and the object is not re-found
    hidden_points: int = 3  # fewer non-ground points than this in the prediction, grown by hidden_margin,
    hidden_margin: float = 0.3  # and the object is hidden or out of view: no box for it in this frame
    refit_starts: int = 3  # clusters near the prediction a re-fit starts from; a later one's box replaces the
    refit_better: float = 1.3  # first's when it holds this many times as many of the points near the
    refit_better_points: int = 5  # prediction, and this many more
    refit_enough: float = 0.6  # a box holding this share of them ends the search
    prediction_holds: float = 0.98  # a prediction holding this share of what the re-fit box holds stays put
    holds_margin: float = 0.1  # m: (both boxes grown by this: a face's points lie half out by noise)
    # With proposals, an object that entered the frame is added when its proposal is scored at least
    # new_object_score, holds new_object_points (fainter ones wait until they are better seen: a box
    # on 20 points is mostly wrong and the next frames show more), and no box there covers more than
    # new_object_overlap of the smaller footprint or has its centre within new_object_distance (m).
    new_object_score: float = SURE_SCORE
    new_object_points: int = 30
    new_object_overlap: float = 0.1
    new_object_distance: float = 1.0
    hidden_strip: float = 0.15  # m: a fit this far from a single keyframe's box may have slid off a hidden face
    strip_inset: float = 0.2  # m: (the object's own rays through the strip, this far in from its sides, see it)
    # ...or taken in something beside the object: where the part of the old box it left still holds
    # occupied_points, and occupied_share of what the fit holds, (occupied_margin m clear of the fit),
    # the object is where it was.
    occupied_points: int = 5
    occupied_share: float = 0.05
    occupied_margin: float = 0.1
    small_object: float = 1.0  # m: footprints smaller than this keep the track's heading
    max_turn: float = 0.6  # rad: a larger one's re-fit turned further than this from the prediction is not it
    edge_on_view: float = 0.5  # an axis along which the line of sight runs less than this share is seen
    #                            edge-on: there the re-fit stays near the prediction (within what the points allow)
    # A track seen once has no velocity: it may have moved as far as its class can in the time
    # since (m/s; 10 Hz frames: a car up to 3 m a frame), along its heading, little across it.
    max_speed: dict[str, float] = field(default_factory=lambda: {
        "Car": 30.0, "Van": 30.0, "Truck": 25.0, "Tram": 20.0, "Cyclist": 10.0,
        "Pedestrian": 3.0, "Person_sitting": 1.0, "Misc": 3.0})
    unknown_speed: float = 15.0  # m/s: an unlabelled track's
    lateral_reach: float = 0.6  # m: how far across its heading an object without a velocity may have moved
    # The re-fit of an unlabelled track is sized by the track's own box under this class's name
    # (the name only says that the vehicle repairs of one-click apply).
    unlabelled_shape: str = "Car"
    # A track with a velocity is first re-fitted on the points in its prediction grown by quick_gate
    # (m) alone, without growing clusters (those beside the prediction lower than quick_clear above
    # its bottom aside: a kerb, ground residue).  That fit stands only where the object stands clear: at
    # least quick_points, every one in the fitted box grown by quick_hold (m), at most
    # quick_band_points (or quick_band_share of them) in a band quick_band (m) wide around it
    # (quick_clear m above its bottom: kerbs and ground residue aside), the box at most quick_grow
    # (m) bigger than the track's on any side and turned less than quick_turn (rad: how far from
    # the track's heading it searches).  Anywhere else (a wall, a neighbour) the full re-fit runs.
    # A track without a velocity (seen once, or unseen for a while) is re-fitted so too where its
    # object is still there: the fit within quick_still (m) of the prediction, and its band along
    # the heading as long as the object may have moved (an object that moved further than the gate
    # shows only part of itself in it, and what is beyond the gate may be as far as that, past an
    # unseen stretch); one that moved is searched for as far as it may have gone.
    quick_gate: float = 0.4
    quick_band: float = 0.3
    quick_band_points: int = 2
    quick_band_share: float = 0.02
    quick_clear: float = 0.3
    quick_hold: float = 0.1
    quick_points: int = 10
    quick_grow: float = 0.5
    quick_turn: float = 0.26
    quick_still: float = 0.2
    # In the world frame (ego motion compensated), a person or a cyclist whose boxes moved at least
    # motion_distance (m) over its history, moving at motion_speed (m/s) or more, faces the way it
    # goes: its points barely tell (a walker is as wide as long; a bicycle's few points are no L-shape).
    motion_heading: tuple[str, ...] = ("Pedestrian", "Cyclist", "Person_sitting")
    motion_speed: float = 0.5
    motion_distance: float = 0.4
    kalman: KalmanConfig = field(default_factory=KalmanConfig)
    register: RegisterConfig = field(default_factory=RegisterConfig)
    # A track without a velocity whose points do not plainly find their place where it was has them
    # slid over its reach (at most slide_reach m along its heading, lateral_reach across) before a re-fit
    slide: SlideConfig = field(default_factory=SlideConfig)
    slide_reach: float = 3.0
    oneclick: OneClickConfig = field(default_factory=OneClickConfig)


DEFAULT_TRACKING = TrackingConfig()  # frozen: one shared default
