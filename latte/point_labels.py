"""Point-wise labels: a semantic class and an instance id for every point of a scan.

The label set is SemanticKITTI's by default (``LABEL_SET``: id, name, colour).  What a frame's
points are labelled with is made of two parts:

* the **first pass**, computed, never stored: the points inside a box take its class (mapped to
  the label set, :data:`CLASS_LABELS`) and its track id + 1 as the instance; where the frame has
  camera masks (:class:`MaskLabels`), the points a mask holds outside every box take the mask's
  class, one instance a mask; ground points take ``road``; the rest stay ``unlabeled`` (0).  It
  follows the boxes as they change.
* the **painted** points, the annotator's (:class:`PaintedLabels`): stored with the frame's
  revision, and winning over the first pass wherever they are.

SemanticKITTI's ``.label`` file holds one little-endian uint32 per point, in the ``.bin``'s point
order: the semantic id in the low 16 bits, the instance id in the high 16 (:func:`to_label_file`,
:func:`from_label_file`).
"""

from __future__ import annotations

import base64
from dataclasses import dataclass

import numpy as np

from latte.annotation import BoxAnnotation

# SemanticKITTI's labels (its semantic-kitti.yaml), with its colours (RGB).  PAINT_LABELS: the 19 it
# evaluates, and unlabeled, the ones the page paints with; the others read and write as they are.
LABEL_SET: dict[int, tuple[str, tuple[int, int, int]]] = {
    0: ("unlabeled", (0, 0, 0)), 1: ("outlier", (255, 0, 0)), 13: ("bus", (100, 80, 250)),
    16: ("on-rails", (0, 0, 255)), 52: ("other-structure", (255, 150, 0)), 60: ("lane-marking", (150, 255, 170)),
    99: ("other-object", (50, 255, 255)), 252: ("moving-car", (100, 150, 245)), 253: ("moving-bicyclist", (0, 0, 255)),
    254: ("moving-person", (255, 40, 200)), 255: ("moving-motorcyclist", (255, 30, 30)),
    256: ("moving-on-rails", (0, 0, 255)), 257: ("moving-bus", (100, 80, 250)), 258: ("moving-truck", (80, 30, 180)),
    259: ("moving-other-vehicle", (0, 0, 255)),
    10: ("car", (100, 150, 245)), 11: ("bicycle", (100, 230, 245)), 15: ("motorcycle", (30, 60, 150)),
    18: ("truck", (80, 30, 180)), 20: ("other-vehicle", (0, 0, 255)), 30: ("person", (255, 30, 30)),
    31: ("bicyclist", (255, 40, 200)), 32: ("motorcyclist", (150, 30, 90)), 40: ("road", (255, 0, 255)),
    44: ("parking", (255, 150, 255)), 48: ("sidewalk", (75, 0, 75)), 49: ("other-ground", (175, 0, 75)),
    50: ("building", (255, 200, 0)), 51: ("fence", (255, 120, 50)), 70: ("vegetation", (0, 175, 0)),
    71: ("trunk", (135, 60, 0)), 72: ("terrain", (150, 240, 80)), 80: ("pole", (255, 240, 150)),
    81: ("traffic-sign", (255, 0, 0)),
}
PAINT_LABELS = (0, 10, 11, 15, 18, 20, 30, 31, 32, 40, 44, 48, 49, 50, 51, 70, 71, 72, 80, 81)
UNLABELED, ROAD = 0, 40
# The box classes as the label set has them (SemanticKITTI counts vans as cars, trams as other vehicles).
CLASS_LABELS = {"Car": 10, "Van": 10, "Truck": 18, "Tram": 20, "Pedestrian": 30, "Person_sitting": 30,
                "Cyclist": 31, "Misc": 0}
MAX_ID = 0xFFFF


@dataclass(frozen=True, eq=False)
class LabelSet:
    """A point label set: ``labels`` id -> (name, RGB colour), the ids the page ``paint``s with, each box
    class's id (``classes``; 0: none) and the ground's (``ground``).  :data:`SEMANTIC_KITTI` by default;
    the class configuration may give another (:class:`latte.labels.config.LabelConfig`)."""

    labels: dict[int, tuple[str, tuple[int, int, int]]]
    paint: tuple[int, ...]
    classes: dict[str, int]
    ground: int

    def to_json(self) -> dict:
        return {"labels": [{"id": k, "name": n, "colour": list(c)} for k, (n, c) in sorted(self.labels.items())],
                "paint": list(self.paint), "classes": dict(self.classes), "ground": self.ground}


class PointLabelError(ValueError):
    """Point labels that cannot be used; the message says why (counts, ids)."""


SEMANTIC_KITTI = LabelSet(LABEL_SET, PAINT_LABELS, CLASS_LABELS, ROAD)


@dataclass(frozen=True, eq=False)
class PaintedLabels:
    """The points an annotator labelled by hand: their ``indices`` (K, int64, sorted, unique) into the
    scan and each one's ``semantic`` and ``instance`` id (K, uint16)."""

    indices: np.ndarray
    semantic: np.ndarray
    instance: np.ndarray
    known: frozenset | None = None  # the label set's ids the semantic ids must be among (None: not checked)

    def __post_init__(self):
        idx = np.asarray(self.indices, dtype=np.int64).ravel()
        sem = np.asarray(self.semantic).ravel()
        ins = np.asarray(self.instance).ravel()
        if not (len(idx) == len(sem) == len(ins)):
            raise PointLabelError(f"painted labels: {len(idx)} indices, {len(sem)} semantic and {len(ins)} "
                                  "instance ids: one of each a point")
        if len(idx) and (idx.min() < 0 or np.any(np.diff(idx) <= 0)):
            raise PointLabelError("painted labels: the point indices must be sorted, unique and not negative")
        for name, values in (("semantic", sem), ("instance", ins)):
            if len(values) and (values.min() < 0 or values.max() > MAX_ID):
                raise PointLabelError(f"painted labels: {name} ids must be 0..{MAX_ID}")
        unknown = sorted(set(np.unique(sem).tolist()) - set(self.known)) if self.known is not None else []
        if unknown:
            raise PointLabelError(f"painted labels: semantic ids {unknown[:5]} are not in the label set")
        for name, values in (("indices", idx), ("semantic", sem.astype(np.uint16)),
                             ("instance", ins.astype(np.uint16))):
            values.setflags(write=False)
            object.__setattr__(self, name, values)

    @classmethod
    def empty(cls) -> PaintedLabels:
        return cls(np.zeros(0, np.int64), np.zeros(0, np.uint16), np.zeros(0, np.uint16))

    def __len__(self) -> int:
        return len(self.indices)

    def check_points(self, count: int) -> None:
        """Raise PointLabelError when an index lies beyond a scan of ``count`` points."""
        if len(self.indices) and self.indices[-1] >= count:
            raise PointLabelError(f"painted labels name point {int(self.indices[-1])}, but the scan has {count} points")

    def same_as(self, other: PaintedLabels) -> bool:
        return all(np.array_equal(getattr(self, k), getattr(other, k)) for k in ("indices", "semantic", "instance"))

    def to_wire(self) -> dict:
        return {"indices": base64_of(self.indices.astype("<i4")), "semantic": base64_of(self.semantic.astype("<u2")),
                "instance": base64_of(self.instance.astype("<u2"))}

    @classmethod
    def from_wire(cls, data, labels: LabelSet | None = None) -> PaintedLabels:
        """``{indices: base64 int32, semantic: base64 uint16, instance: base64 uint16}`` (little-endian), the
        semantic ids among ``labels``' (SemanticKITTI's by default)."""
        if not isinstance(data, dict) or set(data) != {"indices", "semantic", "instance"}:
            raise PointLabelError("painted must be {indices, semantic, instance}, each base64 of little-endian "
                                  "int32 / uint16 / uint16")
        try:
            arrays = [np.frombuffer(base64.b64decode(data[k], validate=True), dtype=t)
                      for k, t in (("indices", "<i4"), ("semantic", "<u2"), ("instance", "<u2"))]
        except (TypeError, ValueError) as exc:
            raise PointLabelError(f"painted labels: not base64 of whole little-endian numbers ({exc})") from None
        return cls(*arrays, known=frozenset((labels or SEMANTIC_KITTI).labels))


def base64_of(values: np.ndarray) -> str:
    """An array's bytes as base64 (the caller picks the little-endian dtype)."""
    return base64.b64encode(np.ascontiguousarray(values).tobytes()).decode()


def box_instances(boxes: list[BoxAnnotation] | tuple[BoxAnnotation, ...]) -> list[int]:
    """Each box's instance id: its track id + 1 (0 is SemanticKITTI's "no instance"; within 16 bits), else
    one no track of the frame has."""
    def of_track(track: int) -> int:
        return (track + 1) & MAX_ID or MAX_ID

    taken = {of_track(b.track_id) for b in boxes if b.track_id is not None}
    out, spare = [], 1
    for box in boxes:
        if box.track_id is not None:
            out.append(of_track(box.track_id))
            continue
        while spare in taken:
            spare += 1
        taken.add(spare)
        out.append(spare)
    return out


@dataclass(frozen=True, eq=False)
class MaskLabels:
    """What the camera's masks say of a frame's points: ``ids`` (N,) the mask each point lies in (-1
    none; the fusion's, ground never in one) and ``classes`` each mask's box class (None: no keyword
    matched its detector word)."""

    ids: np.ndarray
    classes: tuple[str | None, ...]

    @classmethod
    def of(cls, fusion) -> MaskLabels:
        """A camera fusion's masks on the points (:class:`latte.fusion.frame_fusion.FrameFusion`: its ``ids``,
        its instances' detector words through the keyword table)."""
        from latte.labels.classes import keyword_label

        return cls(fusion.ids, tuple(keyword_label(i.class_name) for i in fusion.instances))


def _big_first(boxes) -> list[int]:
    """The boxes' order by volume, biggest first (so that a smaller box inside a big one wins)."""
    return sorted(range(len(boxes)), key=lambda k: -float(np.prod(boxes[k].box.size)))


def box_members(xyz: np.ndarray, boxes) -> list[np.ndarray]:
    """For each box (a :class:`BoxAnnotation`), the indices of the (N, 3) points inside it."""
    xyz = np.asarray(xyz, dtype=np.float64)[:, :3]
    by_x = np.argsort(xyz[:, 0], kind="stable")  # a box looks only at the points within its reach along x
    xs = xyz[by_x, 0]
    out = []
    for box in boxes:
        reach = float(np.hypot(box.box.size[0], box.box.size[1])) / 2
        lo, hi = np.searchsorted(xs, [box.box.center[0] - reach, box.box.center[0] + reach])
        near = by_x[lo:hi]
        out.append(near[box.box.contains(xyz[near])])
    return out


def first_pass(points: np.ndarray, ground: np.ndarray, boxes, masks: MaskLabels | None = None,
               labels: LabelSet | None = None, world=None) -> tuple[np.ndarray, np.ndarray]:
    """The labels the frame gets for free: (semantic, instance), each (N,) uint16.  Ground points are
    road; a point of a camera mask takes the mask's class and an instance of its own; a point inside a
    labelled box takes the box's class and instance over that (the smaller box where two hold it: a
    rider's box inside a bus's); the rest are unlabeled.  ``labels``: the set whose ids these are
    (SemanticKITTI's by default).  ``world``: what the drive's painted static world says of these points,
    ``(semantic, instance, held)`` (:meth:`latte.world_labels.WorldLabels.of_scan`): it wins over the
    ground and the masks on the points inside no box (a box's points are the box's, the static world's
    are those of no box: :func:`latte.world.static_points`)."""
    labels = labels or SEMANTIC_KITTI
    xyz = np.asarray(points, dtype=np.float64)[:, :3]
    semantic = np.where(np.asarray(ground, dtype=bool), labels.ground, UNLABELED).astype(np.uint16)
    instance = np.zeros(len(xyz), np.uint16)
    if masks is not None:
        taken = max(box_instances(boxes), default=0)
        for k, cls in enumerate(masks.classes):
            label = labels.classes.get(cls or "", UNLABELED)
            if label == UNLABELED:
                continue
            held = masks.ids == k
            semantic[held] = label
            instance[held] = min(MAX_ID, taken + 1 + k)
    order = _big_first(boxes)
    members = box_members(xyz, [boxes[k] for k in order])  # once: for the world's points and the boxes' labels
    if world is not None:
        world_semantic, world_instance, held = world
        held = np.array(held, dtype=bool)
        for inside in members:
            held[inside] = False
        semantic[held] = world_semantic[held]
        instance[held] = world_instance[held]
    ids = box_instances(boxes)
    for k, inside in zip(order, members, strict=True):
        label = labels.classes.get(boxes[k].label or "", UNLABELED)
        if label == UNLABELED:
            continue
        semantic[inside] = label
        instance[inside] = ids[k]
    return semantic, instance


def labels_of(points: np.ndarray, ground: np.ndarray, boxes, painted: PaintedLabels | None,
              masks: MaskLabels | None = None, labels: LabelSet | None = None,
              world=None) -> tuple[np.ndarray, np.ndarray]:
    """The frame's labels: the first pass (with the painted world's, ``world``), the painted points over it."""
    semantic, instance = first_pass(points, ground, boxes, masks, labels, world)
    if painted is not None and len(painted):
        painted.check_points(len(semantic))
        semantic[painted.indices] = painted.semantic
        instance[painted.indices] = painted.instance
    return semantic, instance


def to_label_file(semantic: np.ndarray, instance: np.ndarray) -> bytes:
    """SemanticKITTI's ``.label`` bytes: uint32 little-endian, semantic low 16 bits, instance high 16."""
    packed = (np.asarray(instance, dtype=np.uint32) << 16) | np.asarray(semantic, dtype=np.uint32)
    return packed.astype("<u4").tobytes()


def from_label_file(data: bytes, count: int, where: str = "the label file") -> tuple[np.ndarray, np.ndarray]:
    """A ``.label`` file's (semantic, instance) for a scan of ``count`` points; PointLabelError with the
    counts where they differ."""
    if len(data) % 4:
        raise PointLabelError(f"{where}: {len(data)} bytes is not a whole number of uint32 labels")
    if len(data) // 4 != count:
        raise PointLabelError(f"{where} holds {len(data) // 4} labels, but the scan has {count} points")
    packed = np.frombuffer(data, dtype="<u4")
    return (packed & MAX_ID).astype(np.uint16), (packed >> 16).astype(np.uint16)


def write_painted(path, painted: PaintedLabels) -> None:
    """Write painted labels to ``path`` (compressed npz), atomically."""
    import io

    from latte.atomic import atomic_write

    buffer = io.BytesIO()
    np.savez_compressed(buffer, indices=painted.indices.astype("<i4"), semantic=painted.semantic,
                        instance=painted.instance)
    atomic_write(path, buffer.getvalue())


def read_painted(path) -> PaintedLabels:
    """Painted labels from an npz :func:`write_painted` wrote; PointLabelError naming the file otherwise."""
    try:
        with np.load(path, allow_pickle=False) as data:
            return PaintedLabels(data["indices"], data["semantic"], data["instance"])
    except (OSError, KeyError, ValueError) as exc:
        raise PointLabelError(f"painted labels file {path} cannot be read: {exc}") from None
