"""Annotated boxes as the store, the API and the page share them, with strict validation.

A box in JSON: ``{id, track_id, label, center: [x, y, z], size: [l, w, h], yaw,
source, verified, attributes}`` in the LiDAR frame (see ``latte.geometry``).
Parsing never trusts its input: every field is type-checked, numbers must be
finite, and an error names the field and what was allowed.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from typing import Any

from latte.geometry import Box3D, bev_iou
from latte.labels.attributes import check_attributes
from latte.labels.classes import CLASSES

BOX_SOURCES = ("oneclick", "tracked", "fusion", "manual", "imported", "auto", "interpolated")  # who made a box
BOX_KEYS = ("id", "track_id", "label", "center", "size", "yaw", "source", "verified", "attributes")
_ID = re.compile(r"^[A-Za-z0-9_.:-]{1,64}$")
MAX_ATTRIBUTES_BYTES = 4096
MAX_BOXES = 2000
# The ranges a recording's boxes can have: a coordinate within any LiDAR's reach, a size from a
# bollard's to an articulated lorry's, a track id the page's JavaScript numbers hold exactly.
MAX_COORDINATE = 500.0  # metres from the sensor
SIZE_RANGE = (0.01, 30.0)  # metres, (exclusive, inclusive]
MAX_TRACK_ID = 2**53 - 1


class ValidationError(ValueError):
    """Request or file content that does not match the box schema."""


def _finite(value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ValidationError(f"{what}, got {value!r:.40}")
    return float(value)


def _finite_vector(value: Any, name: str) -> tuple[float, float, float]:
    if not isinstance(value, list | tuple) or len(value) != 3:
        raise ValidationError(f"{name} must be a list of 3 numbers, got {value!r:.80}")
    out = [_finite(v, f"{name} must hold finite numbers") for v in value]
    return out[0], out[1], out[2]


def parse_point(value: Any, name: str = "point") -> tuple[float, float, float]:
    """Validate a JSON ``[x, y, z]`` of finite numbers within :data:`MAX_COORDINATE` of the sensor."""
    out = _finite_vector(value, name)
    if max(abs(v) for v in out) > MAX_COORDINATE:
        raise ValidationError(f"{name} must lie within {MAX_COORDINATE:g} m of the sensor on each axis, "
                              f"got {[round(v, 3) for v in out]}")
    return out


def parse_size(value: Any, name: str = "size") -> tuple[float, float, float]:
    """Validate a JSON ``[length, width, height]`` in metres, each within :data:`SIZE_RANGE`."""
    out = _finite_vector(value, name)
    low, high = SIZE_RANGE
    if min(out) <= low or max(out) > high:
        raise ValidationError(f"{name} must be over {low:g} m and at most {high:g} m on each side, got {list(out)}")
    return out


def parse_angle(value: Any, name: str = "yaw") -> float:
    """Validate a finite angle in radians, at most 100 turns (a yaw is wrapped on use)."""
    out = _finite(value, f"{name} must be a finite number")
    if abs(out) > 200 * math.pi:
        raise ValidationError(f"{name} must be an angle in radians (|{name}| <= 200 pi), got {out!r}")
    return out


def parse_label(value: Any, name: str = "label") -> str | None:
    """A class of the class table, or None (no class yet)."""
    if value is not None and value not in CLASSES:
        raise ValidationError(f"{name} {value!r:.40} is not one of {list(CLASSES)} or null")
    return value


def parse_track_id(value: Any, name: str = "track_id") -> int | None:
    """Validate a track id: null, or an integer from 0 to 2^53 - 1."""
    if value is not None and (isinstance(value, bool) or not isinstance(value, int)
                              or not 0 <= value <= MAX_TRACK_ID):
        raise ValidationError(f"{name} must be an integer from 0 to 2^53 - 1 or null, got {value!r:.40}")
    return value


@dataclass(frozen=True)
class BoxAnnotation:
    """One annotated box: geometry plus who made it and what it is."""

    id: str
    box: Box3D
    label: str | None = None
    track_id: int | None = None
    source: str = "manual"
    verified: bool = False
    attributes: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def from_json(cls, data: Any) -> BoxAnnotation:
        """Parse and validate a JSON box; raise :class:`ValidationError` naming the bad field."""
        if not isinstance(data, dict):
            raise ValidationError(f"a box must be a JSON object, got {type(data).__name__}")
        unknown = sorted(set(data) - set(BOX_KEYS))
        if unknown:
            raise ValidationError(f"unknown box field(s) {unknown}; allowed: {list(BOX_KEYS)}")
        for key in ("id", "center", "size", "yaw"):
            if key not in data:
                raise ValidationError(f"box is missing {key!r}")
        box_id = data["id"]
        if not isinstance(box_id, str) or not _ID.match(box_id):
            raise ValidationError(f"box id must be 1-64 characters of A-Z a-z 0-9 _ . : -, got {box_id!r:.80}")
        label = parse_label(data.get("label"))
        track_id = parse_track_id(data.get("track_id"))
        source = data.get("source", "manual")
        if source not in BOX_SOURCES:
            raise ValidationError(f"source {source!r:.40} is not one of {list(BOX_SOURCES)}")
        verified = data.get("verified", False)
        if not isinstance(verified, bool):
            raise ValidationError(f"verified must be true or false, got {verified!r:.40}")
        attributes = data.get("attributes", {})
        if not isinstance(attributes, dict):
            raise ValidationError("attributes must be a JSON object")
        try:
            encoded = json.dumps(attributes, allow_nan=False)
        except (TypeError, ValueError) as exc:
            raise ValidationError(f"attributes must be plain finite JSON: {exc}") from None
        if len(encoded) > MAX_ATTRIBUTES_BYTES:
            raise ValidationError(f"attributes take {len(encoded)} bytes; at most {MAX_ATTRIBUTES_BYTES}")
        wrong = check_attributes(attributes)
        if wrong:
            raise ValidationError(wrong)
        box = Box3D(center=parse_point(data["center"], "center"), size=parse_size(data["size"]),
                    yaw=parse_angle(data["yaw"]))
        return cls(id=box_id, box=box, label=label, track_id=track_id, source=source,
                   verified=verified, attributes=attributes)

    def to_json(self) -> dict[str, Any]:
        """Return the JSON form (plain Python types)."""
        return {
            "id": self.id,
            "track_id": self.track_id,
            "label": self.label,
            "center": list(self.box.center),
            "size": list(self.box.size),
            "yaw": self.box.yaw,
            "source": self.source,
            "verified": self.verified,
            "attributes": self.attributes,
        }


MAX_REGIONS = 500


def _bounded_list(data: Any, expected: str, counted: str, limit: int) -> list:
    """``data`` when it is a list of at most ``limit`` items, else a ValidationError saying so."""
    if not isinstance(data, list):
        raise ValidationError(f"{expected}, got {type(data).__name__}")
    if len(data) > limit:
        raise ValidationError(f"{len(data)} {counted} in one frame; at most {limit}")
    return data


def parse_regions(data: Any) -> list[tuple[float, float, float, float]]:
    """Validate a JSON list of DontCare image regions ``[left, top, right, bottom]`` (pixels)."""
    _bounded_list(data, "dontcare must be a list of [left, top, right, bottom]", "DontCare regions", MAX_REGIONS)
    regions = []
    for i, item in enumerate(data):
        if not isinstance(item, list) or len(item) != 4:
            raise ValidationError(f"dontcare[{i}] must be [left, top, right, bottom]")
        values = [_finite(v, f"dontcare[{i}] must hold finite numbers") for v in item]
        if values[2] < values[0] or values[3] < values[1]:
            raise ValidationError(f"dontcare[{i}] has right < left or bottom < top: {values}")
        regions.append((values[0], values[1], values[2], values[3]))
    return regions


def parse_boxes(data: Any) -> list[BoxAnnotation]:
    """Validate a JSON list of boxes with unique ids."""
    _bounded_list(data, "boxes must be a list", "boxes", MAX_BOXES)
    boxes = []
    for i, item in enumerate(data):
        try:
            boxes.append(BoxAnnotation.from_json(item))
        except ValidationError as exc:
            raise ValidationError(f"boxes[{i}]: {exc}") from None
    ids = [b.id for b in boxes]
    if len(set(ids)) != len(ids):
        dup = sorted({i for i in ids if ids.count(i) > 1})
        raise ValidationError(f"box ids must be unique in a frame; repeated: {dup}")
    return boxes


def find_duplicate(existing: list[BoxAnnotation], box: Box3D, min_iou: float = 0.5) -> BoxAnnotation | None:
    """The box of ``existing`` that is ``box``'s object again (BEV IoU above ``min_iou``, the best), or None."""
    best = max(existing, key=lambda b: bev_iou(b.box, box), default=None)
    return best if best is not None and bev_iou(best.box, box) > min_iou else None


_USER = re.compile(r"^[A-Za-z0-9][A-Za-z0-9 ._@+-]{0,62}[A-Za-z0-9._-]?$")


def check_user(name: str) -> str:
    """An annotator's name: 1-64 letters, digits, spaces and ``._@+-``, starting with a letter or digit."""
    if not isinstance(name, str) or not _USER.match(name) or name != name.strip():
        raise ValidationError(f"an annotator's name is 1-64 letters, digits, spaces and ._@+- "
                              f"(starting with a letter or digit), got {name!r:.80}")
    return name


def merge_boxes(base: list[BoxAnnotation], ours: list[BoxAnnotation],
                theirs: list[BoxAnnotation]) -> list[BoxAnnotation]:
    """Three-way merge by box id of a frame's boxes: ``ours`` was made from ``base``, ``theirs`` was
    saved from ``base`` meanwhile.  A box they added or changed is theirs, a box they deleted stays
    deleted; every other box is ours (what we added, changed or deleted)."""
    before = {b.id: b for b in base}
    changed = [b for b in theirs if before.get(b.id) != b]
    gone = set(before) - {b.id for b in theirs}
    taken = {b.id for b in changed} | gone
    return [b for b in ours if b.id not in taken] + changed
