"""Who stands behind a box, and so what the tool may take from it.

A box is *checked* when a person stands behind it: verified, drawn by hand, or imported from
another tool's labels; only checked boxes are ground truth on the way out (``--verified-only``).
A box the annotator *made* (drawn, one-clicked, one-clicked in a camera mask) or verified, or a
proposal scored sure, is a vehicle the frame *knows*: one-click takes a sparse cluster's heading
from the way such boxes run, never from tracked, interpolated or imported boxes nobody checked.
"""

from __future__ import annotations

import numpy as np

from latte.annotation import BoxAnnotation
from latte.oneclick.config import DEFAULT_CONFIG
from latte.oneclick.policy import VEHICLE_CLASSES
from latte.proposals.config import SURE_SCORE

HAND_SOURCES = ("manual", "imported")  # boxes a person made: drawn here, or another tool's labels
MADE_SOURCES = ("manual", "oneclick", "fusion")  # boxes the annotator made here, by hand or by a click
DUPLICATE_IOU = 0.5  # a new box overlapping an existing one this much (BEV) is that object again
PROPOSAL_OVERLAP = 0.3  # a proposal overlapping a box the annotator has this much (BEV) is not offered
# m: the boxes a click can concern lie this near it: its duplicates (no object is longer than
# one-click's max_extent) and the vehicles whose way a sparse cluster takes (heading_reach)
CLICK_REACH = max(DEFAULT_CONFIG.heading_reach, DEFAULT_CONFIG.max_extent)


def checked(box: BoxAnnotation) -> bool:
    """Whether a person stands behind the box: verified, drawn by hand, or imported labels."""
    return box.verified or box.source in HAND_SOURCES


def sure_proposal(box: BoxAnnotation) -> bool:
    """Whether the box is a proposal scored sure (``SURE_SCORE`` at least)."""
    score = box.attributes.get("score")
    return box.source == "auto" and isinstance(score, (int, float)) and not isinstance(score, bool) \
        and score >= SURE_SCORE


def known_vehicles(boxes: list[BoxAnnotation], point) -> list:
    """The vehicle boxes of ``boxes`` one-click may take the traffic's way from: made
    (``MADE_SOURCES``) or verified by the annotator, or sure proposals; not one holding the clicked
    ``point`` (a box of the object clicked again says nothing new of it)."""
    out = []
    click = np.asarray(point, dtype=np.float64).reshape(1, 3)
    for b in boxes:
        if b.label not in VEHICLE_CLASSES:
            continue
        if not (b.verified or b.source in MADE_SOURCES or sure_proposal(b)):
            continue
        if bool(b.box.contains(click, margin=0.5)[0]):
            continue
        out.append(b.box)
    return out
