"""KITTI tracking labels (``label_02/<sequence>.txt``): one file per sequence.

A line is ``frame track_id`` followed by a KITTI object's fields (see
``latte.labels.kitti``).  Truncation is an integer level there (0 not, 1 partly,
2 largely truncated); DontCare regions have track id -1.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from latte.labels.kitti import KittiObject, _geometry_fields, parse_label_line


@dataclass(frozen=True)
class TrackedObject:
    """One line of a KITTI tracking label file."""

    frame: int
    track_id: int
    object: KittiObject


def truncation_level(truncated: float) -> int:
    """Map a truncated share (0-1) to KITTI tracking's level: 0 (< 0.15), 1 (< 0.5), 2."""
    if truncated < 0:
        return -1
    return 0 if truncated < 0.15 else (1 if truncated < 0.5 else 2)


def parse_tracking_line(line: str) -> TrackedObject:
    """Parse ``frame track_id type ...``; raise ValueError naming the line."""
    fields = line.split()
    if len(fields) not in (17, 18):
        raise ValueError(f"KITTI tracking line needs 17 or 18 fields, got {len(fields)}: {line!r}")
    try:
        frame, track = int(fields[0]), int(fields[1])
    except ValueError as exc:
        raise ValueError(f"frame and track id must be integers in {line!r}") from exc
    return TrackedObject(frame, track, parse_label_line(" ".join(fields[2:])))


def read_tracking_file(path: Path) -> list[TrackedObject]:
    """Read every line of a tracking label file."""
    return [parse_tracking_line(line) for line in Path(path).read_text().splitlines() if line.strip()]


def format_tracking_line(item: TrackedObject) -> str:
    """Format one tracking line (the inverse of :func:`parse_tracking_line`)."""
    obj = item.object
    return " ".join([str(item.frame), str(item.track_id), obj.type,
                     *_geometry_fields(obj, str(int(round(obj.truncated))))])
