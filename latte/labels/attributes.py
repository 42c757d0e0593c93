"""A box's attributes beyond its class: how occluded and how truncated it is, and the free flags the
class configuration names for its class (``[classes] attributes`` in the settings).

Stored in ``BoxAnnotation.attributes``: ``occluded`` (KITTI's level, 0 fully visible, 1 partly
occluded, 2 largely occluded, 3 unknown) and ``truncated`` (0-1, the share of the box outside the
image) where the annotator set them, and ``flags`` (a list of the class's attribute names that hold).
Where the annotator set none, the export computes them: truncation from the camera
(:func:`latte.labels.kitti.project_box_2d`), occlusion from the scan's rays (:mod:`latte.occlusion`).
"""

from __future__ import annotations

import math

OCCLUSION_LEVELS = {0: "fully visible", 1: "partly occluded", 2: "largely occluded", 3: "unknown"}
MAX_FLAGS, MAX_FLAG_CHARS = 16, 40

# What annotators of driving data are asked about each class, beyond its box (nuScenes' and
# SUSTechPOINTS' attribute sets, cut to the KITTI classes).
DEFAULT_FLAGS: dict[str, tuple[str, ...]] = {
    "Car": ("parked", "door open", "emergency vehicle"),
    "Van": ("parked", "door open"),
    "Truck": ("parked", "with trailer"),
    "Tram": ("stopped",),
    "Pedestrian": ("sitting or lying", "child", "with stroller or wheelchair", "carrying an object"),
    "Person_sitting": ("on a bench", "on the ground"),
    "Cyclist": ("motorcycle", "pushing the bicycle", "parked without rider"),
    "Misc": (),
}


def check_attributes(attributes: dict) -> str | None:
    """What is wrong with a box's ``occluded``, ``truncated`` and ``flags`` attributes, or None."""
    occluded = attributes.get("occluded")
    if occluded is not None and (isinstance(occluded, bool) or occluded not in OCCLUSION_LEVELS):
        names = ", ".join(OCCLUSION_LEVELS.values())
        return f"attributes.occluded must be 0, 1, 2 or 3 ({names}), got {occluded!r:.40}"
    truncated = attributes.get("truncated")
    if truncated is not None and (isinstance(truncated, bool) or not isinstance(truncated, int | float)
                                  or not math.isfinite(truncated) or not 0.0 <= truncated <= 1.0):
        return f"attributes.truncated must be a number from 0 to 1, got {truncated!r:.40}"
    flags = attributes.get("flags")
    if flags is not None:
        if not isinstance(flags, list) or len(flags) > MAX_FLAGS or not all(
                isinstance(f, str) and 0 < len(f) <= MAX_FLAG_CHARS for f in flags) or len(set(flags)) != len(flags):
            return (f"attributes.flags must be a list of at most {MAX_FLAGS} different names of 1-{MAX_FLAG_CHARS} "
                    f"characters, got {flags!r:.60}")
    return None


def set_occluded(attributes: dict) -> int | None:
    """The occlusion level the annotator set, or None."""
    value = attributes.get("occluded")
    return value if value in OCCLUSION_LEVELS and not isinstance(value, bool) else None


def set_truncated(attributes: dict) -> float | None:
    """The truncation the annotator set, or None."""
    value = attributes.get("truncated")
    return float(value) if isinstance(value, int | float) and not isinstance(value, bool) else None


def flags_of(attributes: dict) -> list[str]:
    flags = attributes.get("flags")
    return list(flags) if isinstance(flags, list) else []


def flags_text(attributes: dict) -> str:
    """The flags as SUSTechPOINTS' ``obj_attr`` holds them: one string, comma-separated."""
    return ", ".join(flags_of(attributes))


def parse_flags_text(text) -> list[str]:
    """SUSTechPOINTS' ``obj_attr`` as flags (its parts, each once, in order); [] for anything but a string."""
    if not isinstance(text, str):
        return []
    out: list[str] = []
    for part in text.split(","):
        part = part.strip()[:MAX_FLAG_CHARS]
        if part and part not in out:
            out.append(part)
    return out[:MAX_FLAGS]
