"""SUSTechPOINTS labels: ``label/<frame>.json``, a list of objects (or ``{"objs": [...]}``), each
``{"obj_type", "obj_id", "psr": {"position", "rotation", "scale"}}`` with x/y/z members, in the
point cloud's own frame.

``scale`` is the extent along the box's own axes (x the length, along the heading, as
SUSTechPOINTS' KITTI converter reads it), ``rotation`` the Euler angles (z the heading).
The tool's boxes turn about z only: an imported box keeps its roll, pitch and type in
``attributes["sustech"]``, and an export writes them back, so a scene moved over and back
keeps what the tool does not edit.  ``obj_attr``, SUSTechPOINTS' free attribute text, holds the
box's flags (comma-separated); the occlusion and truncation an annotator set go beside it as
``occluded`` and ``truncated``.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

from latte.annotation import BoxAnnotation
from latte.geometry import Box3D
from latte.jsonfile import read_json
from latte.labels.attributes import (
    check_attributes,
    flags_of,
    flags_text,
    parse_flags_text,
    set_occluded,
    set_truncated,
)

# SUSTechPOINTS' own object types the seed's keyword table has no word for (its others, Car,
# Pedestrian, Van, Bus, Truck, PoliceCar, BicycleRider and so on, are read through that table
# word by word, "PoliceCar" as "police car").  A type matching nothing imports without a label.
SUSTECH_TYPES = {
    "rider": "Cyclist", "motor": "Cyclist", "scooter": "Cyclist", "scooterrider": "Cyclist",
    "motorcylerider": "Cyclist", "motorcyclerider": "Cyclist", "tricycle": "Cyclist",
    "child": "Pedestrian", "roadworker": "Pedestrian",
    "longvehicle": "Truck", "tourcar": "Van",
}


def type_label(obj_type: str) -> str | None:
    """The tool's class for a SUSTechPOINTS ``obj_type`` (its own types first, then the keyword table)."""
    from latte.labels.classes import CLASSES, keyword_label

    if obj_type in CLASSES:
        return obj_type
    if obj_type.lower() in SUSTECH_TYPES:
        return SUSTECH_TYPES[obj_type.lower()]
    words = re.sub(r"(?<=[a-z])(?=[A-Z])", " ", obj_type)  # CamelCase: one word each
    return keyword_label(words.replace("_", " "))


class SustechError(ValueError):
    """A SUSTechPOINTS label file that cannot be read; the message names the file and the object."""


def _xyz(value, what: str) -> tuple[float, float, float]:
    if not isinstance(value, dict):
        raise ValueError(f"{what} must be an object with x, y, z")
    out = []
    for axis in "xyz":
        v = value.get(axis, 0.0)
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise ValueError(f"{what}.{axis} must be a finite number, got {v!r:.40}")
        out.append(float(v))
    return out[0], out[1], out[2]


def read_label(path: Path) -> list[dict]:
    """The objects of a label file, each ``{obj_type, obj_id, box, roll, pitch}``."""
    data = read_json(path, SustechError)
    if isinstance(data, dict):
        data = data.get("objs")
    if not isinstance(data, list):
        raise SustechError(f"{path}: a list of objects (or {{\"objs\": [...]}}) is expected")
    objects = []
    for k, obj in enumerate(data):
        try:
            if not isinstance(obj, dict) or not isinstance(obj.get("psr"), dict):
                raise ValueError("no 'psr'")
            psr = obj["psr"]
            position = _xyz(psr.get("position"), "position")
            roll, pitch, yaw = _xyz(psr.get("rotation", {}), "rotation")
            scale = _xyz(psr.get("scale"), "scale")
            if min(scale) <= 0:
                raise ValueError(f"scale must be positive, got {scale}")
            obj_type = obj.get("obj_type", "")
            obj_id = obj.get("obj_id", "")
            if not isinstance(obj_type, str) or not isinstance(obj_id, str | int) or isinstance(obj_id, bool):
                raise ValueError("obj_type must be a string and obj_id a string or a number")
        except ValueError as exc:
            raise SustechError(f"{path}: object {k}: {exc}") from None
        objects.append({"obj_type": obj_type, "obj_id": str(obj_id), "box": Box3D(position, scale, yaw),
                        "roll": roll, "pitch": pitch, "attributes": _attributes_of(obj)})
    return objects


def _attributes_of(obj: dict) -> dict:
    """An object's ``obj_attr`` as the box's flags, and the ``occluded`` / ``truncated`` this tool writes
    beside it, where they are valid (anything else of another tool's is left out, never refused)."""
    out: dict = {}
    flags = parse_flags_text(obj.get("obj_attr"))
    if flags:
        out["flags"] = flags
    for key in ("occluded", "truncated"):
        if key in obj and check_attributes({key: obj[key]}) is None:
            out[key] = obj[key]
    return out


def _obj_id(box: BoxAnnotation, kept: dict) -> str:
    """The imported ``obj_id`` while the box is still on the track it was imported to, else its track id."""
    if isinstance(kept.get("obj_id"), str) and kept.get("obj_id") and kept.get("track_id") == box.track_id:
        return kept["obj_id"]
    return "" if box.track_id is None else str(box.track_id)


def to_object(box: BoxAnnotation) -> dict:
    """A box as a SUSTechPOINTS object (its imported type, roll and pitch where it has them)."""
    kept = box.attributes.get("sustech") if isinstance(box.attributes.get("sustech"), dict) else {}
    obj_type = kept.get("obj_type") if isinstance(kept.get("obj_type"), str) and kept.get("obj_type") else None
    if obj_type is None or (box.label is not None and kept.get("label") != box.label):
        obj_type = box.label or "Unknown"  # the label was changed here: it wins
    roll = kept.get("roll", 0.0) if isinstance(kept.get("roll"), int | float) else 0.0
    pitch = kept.get("pitch", 0.0) if isinstance(kept.get("pitch"), int | float) else 0.0
    b = box.box
    out = {
        "obj_type": obj_type,
        "obj_id": _obj_id(box, kept),
        "psr": {"position": dict(zip("xyz", map(float, b.center), strict=True)),
                "rotation": {"x": float(roll), "y": float(pitch), "z": float(b.yaw)},
                "scale": dict(zip("xyz", map(float, b.size), strict=True))},
    }
    if flags_of(box.attributes):
        out["obj_attr"] = flags_text(box.attributes)  # SUSTechPOINTS' own free attribute field
    for key, value in (("occluded", set_occluded(box.attributes)), ("truncated", set_truncated(box.attributes))):
        if value is not None:
            out[key] = value  # the annotator's; other readers of the format pass over keys they do not know
    return out
