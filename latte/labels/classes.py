"""The KITTI label classes and the seed's keyword table (detector words -> classes)."""

from __future__ import annotations

import re

CLASSES = ("Car", "Van", "Truck", "Pedestrian", "Person_sitting", "Cyclist", "Tram", "Misc")

# The seed's Table 1, plus "rickshaw" (its retrained local vehicle).  A word
# matching nothing gives no label: there is never a silent default.
KEYWORDS: dict[str, str] = {
    "car": "Car",
    "van": "Van", "minivan": "Van", "bus": "Van", "minibus": "Van",
    "truck": "Truck",
    "person": "Pedestrian", "man": "Pedestrian", "woman": "Pedestrian",
    "walker": "Pedestrian", "pedestrian": "Pedestrian",
    "cyclist": "Cyclist", "motorcyclist": "Cyclist", "bicyclist": "Cyclist",
    "bicycle": "Cyclist", "motorcycle": "Cyclist", "bike": "Cyclist",
    "motorbike": "Cyclist", "unicycle": "Cyclist", "rickshaw": "Cyclist",
}


def class_of(name: str) -> str | None:
    """A label name from another tool or data set as a class: one of :data:`CLASSES` as it is, else
    through the keyword table (Argoverse's PEDESTRIAN is a Pedestrian), else None."""
    return name if name in CLASSES else keyword_label(name)


def keyword_label(words: str) -> str | None:
    """Map a detector or classifier phrase ("sports car, sport car") to a class, or None.

    The phrase is split on commas and whitespace and the first word found in the
    keyword table decides, as the seed's ``get_keyword`` does.
    """
    for word in re.split(r"[,\s]+", words.lower()):
        if word in KEYWORDS:
            return KEYWORDS[word]
    return None
