"""Measuring one-click and proposals against reference boxes (KITTI labels or hand-checked fixtures).

One protocol for the benches and the tests: click the non-ground point nearest each
reference box's centre (the annotator clicks the object, not a stray point), compare the
fitted box; proposals are matched one to one at BEV IoU >= 0.5.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment

from latte.geometry import Box3D, bev_iou, iou_3d
from latte.labels.formats import JSON_FORMAT
from latte.oneclick import NoObjectError, one_click

VEHICLES = ("Car", "Van", "Truck")
RAW_REFERENCE = Path(__file__).resolve().parents[1] / "tests" / "fixtures" / "raw_reference"


@dataclass(frozen=True)
class ClickOutcome:
    """One reference box one-clicked: its ``label``, ``points`` inside it, the fitted box's IoUs and
    heading error (degrees, mod 180), the class the fit chose, or the refusal."""

    label: str
    points: int
    bev: float
    iou3d: float
    heading: float
    shape_class: str | None
    refused: str | None = None
    facing: float = 180.0  # degrees between the fitted and the reference heading, direction included


# The real labelled frames are split once: quality is tuned (and tests assert) on the tuning part
# only; the report part is measured by the benches and never tuned on.  The tuning part is what
# the rules were tuned on before the split: KITTI object frames 000000-000007, the first Argoverse
# sweep and the raw drive's hand-checked reference frames.  Every other labelled frame (any KITTI
# object frame besides these, under ``LATTE_KITTI_DATA``) is the report part.
TUNING_FRAMES = {
    "object-training": frozenset(f"{i:06d}" for i in range(8)),
    "argoverse-training": frozenset({"000000"}),
}


def split_of(sequence_id: str, frame_id: str) -> str:
    """``"tuning"`` or ``"report"``: which part of the real labelled frames a frame belongs to."""
    return "tuning" if frame_id in TUNING_FRAMES.get(sequence_id, ()) else "report"


def reference_frames(path: Path) -> dict[str, list[tuple[str, Box3D]]]:
    """``{frame_id: [(label, box)]}`` from a JSON export file (the fixture's format)."""
    doc = json.loads(Path(path).read_text())
    if doc.get("format") != JSON_FORMAT:
        raise ValueError(f"{path} is not a latte JSON export")
    return {fid: [(b["label"], Box3D(b["center"], b["size"], b["yaw"])) for b in frame["boxes"]]
            for fid, frame in doc["frames"].items()}


def facing_error(a: float, b: float) -> float:
    """Degrees between two headings, direction included (0-180): a box facing backwards is 180 off."""
    return abs(math.degrees(math.remainder(a - b, 2 * math.pi)))


def heading_error(a: float, b: float) -> float:
    """Degrees between two headings, modulo 180 (a box's front and back look alike)."""
    d = (a - b) % math.pi
    return math.degrees(min(d, math.pi - d))


def click_each(index, points: np.ndarray, references: list[tuple[str, Box3D]],
               known: list[Box3D] | None = None) -> list[ClickOutcome]:
    """One-click every reference box at the non-ground point nearest its centre.  ``known``: the
    frame's vehicle boxes an annotator has (its sure proposals), one-click's neighbours, those
    touching the clicked reference box left out."""
    out = []
    xyz = index.object_xyz
    for label, box in references:
        n = int(np.count_nonzero(box.contains(points)))
        click = xyz[np.argmin(np.linalg.norm(xyz - np.asarray(box.center), axis=1))]
        neighbours = [b for b in known if bev_iou(b, box) == 0] if known is not None else ()
        try:
            result = one_click(index, click, neighbours=neighbours)
        except NoObjectError as exc:
            out.append(ClickOutcome(label, n, 0.0, 0.0, 90.0, None, str(exc)))
            continue
        out.append(ClickOutcome(label, n, bev_iou(result.box, box), iou_3d(result.box, box),
                                heading_error(result.box.yaw, box.yaw), result.shape_class,
                                facing=facing_error(result.box.yaw, box.yaw)))
    return out


def matched(boxes: list[Box3D], truth: list[Box3D], min_iou: float = 0.5) -> list[tuple[int, int]]:
    """One-to-one pairs ``(i, j)`` of ``boxes[i]`` and ``truth[j]`` at BEV IoU >= ``min_iou``."""
    if not boxes or not truth:
        return []
    cost = -np.array([[bev_iou(b, t) for t in truth] for b in boxes])
    return [(i, j) for i, j in zip(*linear_sum_assignment(cost), strict=True) if -cost[i, j] >= min_iou]
