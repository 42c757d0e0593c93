"""Colour masks + mask definitions + dataset info -> a COCO instances file.

    python -m tools.synth_coco.coco_json --dataset OUT [--output OUT/coco_instances.json]

Reads ``mask_definitions.json`` and ``dataset_info.json`` (as ``compose`` writes them, or
written by hand for masks painted in an image editor).  Each mask image is split into
its colours at once (one ``np.unique`` over packed RGB values, not a loop over pixels);
each instance's outline becomes polygons as the seed makes them: contours at level 0.5
of the padded mask, simplified by 1 pixel (shapely, topology not preserved), but placed
in COCO's pixel-corner coordinates (the seed's are half a pixel off).  Categories
are the super-categories' categories, with ids from 1 in the order listed.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from pycocotools import mask as coco_mask
from shapely.geometry import MultiPolygon, Polygon
from skimage import measure
from tqdm import tqdm

from latte.atomic import atomic_write
from latte.dataset import load_image
from latte.segmentation.coco import mask_annotation, quiet_pycocotools
from tools.synth_coco.compose import colour_key, pack_rgb, unpack_rgb


class CocoJsonError(ValueError):
    """Definitions or masks that do not make a COCO file; the message lists what is wrong."""


def split_colours(mask: np.ndarray) -> dict[tuple[int, int, int], np.ndarray]:
    """Split an (H, W, 3) uint8 colour mask into ``{(r, g, b): (H, W) bool}``; black is background."""
    packed = pack_rgb(mask)
    values, inverse = np.unique(packed.reshape(-1), return_inverse=True)
    inverse = inverse.reshape(packed.shape)
    return {unpack_rgb(value): inverse == k for k, value in enumerate(values) if value}


MIN_POLYGON_IOU = 0.9  # a simplified outline must keep this IoU with its mask, else it is simplified less


def polygons_iou(segmentation: list[list[float]], mask: np.ndarray) -> float:
    """IoU of COCO polygons, rasterised by pycocotools, with an (H, W) bool mask."""
    if not segmentation:
        return 0.0
    height, width = mask.shape
    with quiet_pycocotools():
        decoded = coco_mask.decode(coco_mask.merge(coco_mask.frPyObjects(segmentation, height, width))).astype(bool)
    return float((decoded & mask).sum() / max(1, (decoded | mask).sum()))


def mask_polygons(mask: np.ndarray, tolerance: float = 1.0) -> tuple[list[list[float]], MultiPolygon | None]:
    """COCO polygons ``[[x0, y0, x1, y1, ...], ...]`` of an (H, W) bool mask, and their shapely union.

    Simplified by ``tolerance`` pixels; where that drops the polygons' IoU with the mask
    under 0.9 (small or thin instances), by half as much, down to not at all.
    """
    for tol in (tolerance, tolerance / 2, 0.0):
        segmentation, shape = _polygons(mask, tol)
        if shape is None or tol == 0.0 or polygons_iou(segmentation, mask) >= MIN_POLYGON_IOU:
            return segmentation, shape
    return segmentation, shape


def _polygons(mask: np.ndarray, tolerance: float) -> tuple[list[list[float]], MultiPolygon | None]:
    padded = np.pad(mask.astype(np.uint8), 1)
    polygons, segmentation = [], []
    for contour in measure.find_contours(padded, 0.5, positive_orientation="low"):
        # (row, col) of the padded mask -> (x, y) in COCO's pixel-corner coordinates: -1 for the
        # padding, +0.5 from pixel centres to corners (the seed's -1 alone shifts outlines by half a pixel).
        xy = np.fliplr(contour) - 0.5
        if len(xy) < 3:
            continue
        polygon = Polygon(xy)
        if tolerance > 0:
            polygon = polygon.simplify(tolerance, preserve_topology=False)
        parts = polygon.geoms if isinstance(polygon, MultiPolygon) else [polygon]
        for part in parts:
            if part.is_empty or part.area < 1.0 or not isinstance(part, Polygon):
                continue
            coords = np.asarray(part.exterior.coords)[:-1]
            if len(coords) >= 3:
                polygons.append(part)
                segmentation.append(np.round(coords, 2).reshape(-1).tolist())
    return segmentation, (MultiPolygon(polygons) if polygons else None)


def create_coco(dataset_dir: Path, definitions_path: Path | None = None, info_path: Path | None = None,
                tolerance: float = 1.0, progress: bool = True) -> tuple[dict, list[str]]:
    """Return the COCO document and notes (instances too small for a polygon, left out)."""
    dataset_dir = Path(dataset_dir)
    definitions_path = definitions_path or dataset_dir / "mask_definitions.json"
    info_path = info_path or dataset_dir / "dataset_info.json"
    try:
        definitions = json.loads(Path(definitions_path).read_text())
        info = json.loads(Path(info_path).read_text())
        masks, super_categories = definitions["masks"], definitions["super_categories"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise CocoJsonError(f"cannot read the mask definitions / dataset info: {exc}") from None
    categories, category_ids = [], {}
    for super_category, names in super_categories.items():
        for name in names:
            if (super_category, name) not in category_ids:
                category_ids[(super_category, name)] = len(categories) + 1
                categories.append({"supercategory": super_category, "id": len(categories) + 1, "name": name})
    license_ = info.get("license") or {"id": 0, "name": "", "url": ""}
    doc = {"info": info.get("info", {}), "licenses": [license_], "images": [], "annotations": [],
           "categories": categories}
    missing, notes = [], []
    for image_id, (image_path, entry) in enumerate(tqdm(sorted(masks.items()), desc="COCO JSON", unit="image",
                                                        disable=not progress), start=1):
        try:
            mask = load_image(dataset_dir / entry["mask"])
        except (OSError, KeyError, TypeError) as exc:
            raise CocoJsonError(f"{image_path}: cannot read its mask: {exc}") from None
        colours = entry.get("color_categories", {})
        doc["images"].append({"license": license_.get("id", 0), "file_name": Path(image_path).name,
                              "width": int(mask.shape[1]), "height": int(mask.shape[0]), "id": image_id})
        for colour, instance in split_colours(mask).items():
            key = colour_key(colour)
            if key not in colours:
                missing.append(f"{entry['mask']}: {key}")
                continue
            definition = colours[key]
            cat = category_ids.get((definition.get("super_category"), definition.get("category")))
            if cat is None:
                raise CocoJsonError(f"{entry['mask']}: colour {key} names {definition}, which is not among "
                                    "the super-categories")
            segmentation, shape = mask_polygons(instance, tolerance)
            if shape is None:
                notes.append(f"{entry['mask']}: instance {key} ({int(instance.sum())} px) is too small for a "
                             "polygon, left out")
                continue
            doc["annotations"].append(mask_annotation(len(doc["annotations"]) + 1, image_id, cat, instance,
                                                      segmentation))
    if missing:
        shown = "; ".join(missing[:20]) + (f"; and {len(missing) - 20} more" if len(missing) > 20 else "")
        raise CocoJsonError(f"{len(missing)} mask colour(s) are not in the mask definitions: {shown}")
    return doc, notes


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m tools.synth_coco.coco_json", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--dataset", type=Path, required=True, help="the dataset folder (masks/ and the JSON files)")
    parser.add_argument("--mask-definitions", type=Path, help="default: DATASET/mask_definitions.json")
    parser.add_argument("--dataset-info", type=Path, help="default: DATASET/dataset_info.json")
    parser.add_argument("--output", type=Path, help="default: DATASET/coco_instances.json")
    parser.add_argument("--tolerance", type=float, default=1.0, help="polygon simplification in pixels (default 1)")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        doc, notes = create_coco(args.dataset, args.mask_definitions, args.dataset_info, args.tolerance)
    except CocoJsonError as exc:
        print(f"coco_json: {exc}", file=sys.stderr)
        return 2
    for note in notes:
        print(f"  {note}")
    output = args.output or args.dataset / "coco_instances.json"
    atomic_write(output, json.dumps(doc).encode())
    print(f"{len(doc['images'])} images, {len(doc['annotations'])} annotations, "
          f"{len(doc['categories'])} categories -> {output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
