"""KITTI object labels (``label_2``): parsing and conversion to LiDAR-frame boxes.

A KITTI label is in the rectified camera frame (see ``latte.calibration``):
``location`` is the bottom centre of the box, dimensions are ``h w l``, and
``rotation_y`` turns the object's heading about the camera's y (down) axis,
zero when it points along camera +x.  Conversion goes through the frame's
calibration; nothing else in the library sees camera-frame boxes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from latte.calibration import NEAR_PLANE, Calibration
from latte.geometry import Box3D, wrap_angle


@dataclass(frozen=True)
class KittiObject:
    """One line of a KITTI ``label_2`` file."""

    type: str
    truncated: float
    occluded: int
    alpha: float
    bbox: tuple[float, float, float, float]  # left, top, right, bottom (pixels)
    dimensions: tuple[float, float, float]  # h, w, l (metres)
    location: tuple[float, float, float]  # bottom centre, rect camera frame
    rotation_y: float
    score: float | None = None

    @property
    def is_dontcare(self) -> bool:
        return self.type == "DontCare"


def parse_label_line(line: str) -> KittiObject:
    """Parse one label line (15 fields, or 16 with a score); raise ValueError naming the line."""
    fields = line.split()
    if len(fields) not in (15, 16):
        raise ValueError(f"KITTI label line needs 15 or 16 fields, got {len(fields)}: {line!r}")
    try:
        v = [float(x) for x in fields[1:]]
    except ValueError as exc:
        raise ValueError(f"non-numeric field in KITTI label line {line!r}") from exc
    return KittiObject(
        type=fields[0], truncated=v[0], occluded=int(v[1]), alpha=v[2],
        bbox=(v[3], v[4], v[5], v[6]), dimensions=(v[7], v[8], v[9]),
        location=(v[10], v[11], v[12]), rotation_y=v[13],
        score=v[14] if len(v) == 15 else None,
    )


def read_label_file(path: Path) -> list[KittiObject]:
    """Read every object of a ``label_2`` file."""
    return [parse_label_line(line) for line in Path(path).read_text().splitlines() if line.strip()]


def object_to_box(obj: KittiObject, calib: Calibration) -> Box3D:
    """Convert a camera-frame KITTI object to a LiDAR-frame :class:`Box3D`."""
    h, w, l = obj.dimensions
    x, y, z = obj.location
    centre_rect = np.array([[x, y - h / 2, z]])  # camera y points down
    centre = calib.rect_to_velo(centre_rect)[0]
    heading_rect = np.array([math.cos(obj.rotation_y), 0.0, -math.sin(obj.rotation_y)])
    heading = calib.T_velo_rect[:3, :3] @ heading_rect
    yaw = math.atan2(heading[1], heading[0])
    return Box3D(center=tuple(centre), size=(l, w, h), yaw=wrap_angle(yaw))


def box_to_object(
    box: Box3D, calib: Calibration, type_: str, bbox: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0),
    truncated: float = 0.0, occluded: int = 0,
) -> KittiObject:
    """Convert a LiDAR-frame :class:`Box3D` to a camera-frame KITTI object (inverse of :func:`object_to_box`)."""
    l, w, h = box.size
    centre_rect = calib.velo_to_rect(np.array([box.center]))[0]
    heading_velo = np.array([math.cos(box.yaw), math.sin(box.yaw), 0.0])
    heading = calib.T_rect_velo[:3, :3] @ heading_velo
    rotation_y = wrap_angle(math.atan2(-heading[2], heading[0]))
    location = (float(centre_rect[0]), float(centre_rect[1] + h / 2), float(centre_rect[2]))
    alpha = wrap_angle(rotation_y - math.atan2(location[0], location[2]))
    return KittiObject(
        type=type_, truncated=truncated, occluded=occluded, alpha=alpha, bbox=bbox,
        dimensions=(h, w, l), location=location, rotation_y=rotation_y,
    )


def format_label_line(obj: KittiObject) -> str:
    """Format one KITTI label line (the inverse of :func:`parse_label_line`)."""
    return " ".join([obj.type, *_geometry_fields(obj, f"{obj.truncated:.2f}")])


def _geometry_fields(obj: KittiObject, truncated: str) -> list[str]:
    """The fields after the type; 3D values with 4 decimals (KITTI's own files have 2)."""
    fields = [
        truncated, str(int(obj.occluded)), f"{obj.alpha:.4f}",
        *(f"{v:.2f}" for v in obj.bbox), *(f"{v:.4f}" for v in obj.dimensions),
        *(f"{v:.4f}" for v in obj.location), f"{obj.rotation_y:.4f}",
    ]
    if obj.score is not None:
        fields.append(f"{obj.score:.4f}")
    return fields


# Box3D.corners() order: bottom 0-3 then top 4-7 around the footprint.
BOX_EDGES = ((0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4), (0, 4), (1, 5), (2, 6), (3, 7))


def project_box_2d(
    box: Box3D, calib: Calibration, image_size: tuple[int, int]
) -> tuple[tuple[float, float, float, float], float] | None:
    """Project a LiDAR-frame box into the image: its clipped 2D box and its truncation.

    The 2D box bounds the projections of the box's corners, with the edges that
    cross the camera's near plane cut there, then clipped to the ``(width, height)``
    image.  Truncation is the share of the unclipped 2D box's area outside the
    image (0 = fully inside).  Returns None when no part is in front of the camera
    or inside the image.
    """
    rect = calib.velo_to_rect(box.corners())
    if not np.all(np.isfinite(rect)):
        return None
    points = [rect[i] for i in range(8) if rect[i, 2] >= NEAR_PLANE]
    for i, j in BOX_EDGES:
        zi, zj = rect[i, 2], rect[j, 2]
        if (zi - NEAR_PLANE) * (zj - NEAR_PLANE) < 0:
            t = (NEAR_PLANE - zi) / (zj - zi)
            cut = rect[i] + t * (rect[j] - rect[i])
            cut[2] = NEAR_PLANE  # on the plane exactly: rounding put some cuts a hair in front, without a pixel
            points.append(cut)
    if not points:
        return None
    uv, _ = calib.project_rect(np.array(points))
    if not np.all(np.isfinite(uv)):
        return None
    left, top = uv.min(axis=0)
    right, bottom = uv.max(axis=0)
    width, height = image_size
    cl, ct = max(left, 0.0), max(top, 0.0)
    cr, cb = min(right, width - 1.0), min(bottom, height - 1.0)
    if cr <= cl or cb <= ct:
        return None
    full = max((right - left) * (bottom - top), 1e-9)
    truncation = float(np.clip(1.0 - (cr - cl) * (cb - ct) / full, 0.0, 1.0))
    return (float(cl), float(ct), float(cr), float(cb)), truncation


def dontcare_object(region: tuple[float, float, float, float]) -> KittiObject:
    """Return KITTI's DontCare line for an image region (left, top, right, bottom)."""
    return KittiObject(
        "DontCare", -1.0, -1, -10.0, tuple(region), (-1.0, -1.0, -1.0), (-1000.0, -1000.0, -1000.0), -10.0
    )
