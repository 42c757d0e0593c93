"""Evaluate a Mask R-CNN checkpoint on a COCO-format set: precision, recall, confusion, AP.

    python -m tools.detection.evaluate --checkpoint runs/x/last.pth --images V/images \\
        --annotations V/coco_instances.json --output runs/x/eval [--min-score 0.85]

- Precision and recall at mask IoU >= ``--iou`` (0.5) of the detections at or above
  ``--min-score``: each ground-truth instance matched at most once, best score first,
  the class has to agree.
- The confusion matrix (``confusion_matrix.png``): the same detections matched to the
  ground truth whatever the class; rows the true class ("background" for a detection
  matching nothing), columns the predicted class ("missed" for an unmatched instance).
- Mask and box AP through pycocotools' COCOeval, on every detection the model keeps
  (score >= 0.05, as COCO evaluation does).

Everything is written to ``evaluation.json`` and printed.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys
from pathlib import Path

import numpy as np
from pycocotools import mask as coco_mask
from pycocotools.cocoeval import COCOeval
from tqdm import tqdm

from latte.atomic import atomic_write
from latte.segmentation.base import DEFAULT_MIN_SCORE
from latte.segmentation.coco import encode_rle, quiet_pycocotools
from latte.segmentation.maskrcnn import MaskRCNNSegmenter, load_maskrcnn
from latte.segmentation.weights import CheckpointError, WeightsUnavailable
from tools.detection.data import CocoDataError, CocoInstances

AP_MIN_SCORE = 0.05


def _iou(detections: list[dict], truths: list[dict]) -> np.ndarray:
    if not detections or not truths:
        return np.zeros((len(detections), len(truths)))
    with quiet_pycocotools():
        return np.asarray(coco_mask.iou([d["rle"] for d in detections], [t["rle"] for t in truths],
                                        [0] * len(truths)))


def match(detections: list[dict], truths: list[dict], iou: float, same_class: bool) -> list[tuple[int, int]]:
    """Greedy best-score-first matching; returns (detection index, truth index) pairs."""
    overlaps = _iou(detections, truths)
    taken, pairs = set(), []
    for d in sorted(range(len(detections)), key=lambda k: -detections[k]["score"]):
        best, best_iou = None, iou
        for t in range(len(truths)):
            if t in taken or overlaps[d, t] < best_iou:
                continue
            if same_class and truths[t]["name"] != detections[d]["name"]:
                continue
            best, best_iou = t, overlaps[d, t]
        if best is not None:
            taken.add(best)
            pairs.append((d, best))
    return pairs


def evaluate(segmenter: MaskRCNNSegmenter, images_dir: Path, annotation_file: Path, output: Path,
             min_score: float = DEFAULT_MIN_SCORE, iou: float = 0.5, progress: bool = True) -> dict:
    """Run the model over the set and write ``evaluation.json`` and ``confusion_matrix.png``."""
    dataset = CocoInstances(images_dir, annotation_file, max_instances=10**6)
    kept_score, segmenter.min_score = segmenter.min_score, AP_MIN_SCORE  # AP wants the low-scored ones too
    try:
        return _evaluate(segmenter, dataset, output, min_score, iou, progress)
    finally:
        segmenter.min_score = kept_score


def _evaluate(segmenter, dataset: CocoInstances, output: Path, min_score: float, iou: float, progress: bool) -> dict:
    coco = dataset.coco
    cat_of_name = {c["name"]: c["id"] for c in coco.loadCats(coco.getCatIds())}
    truth_names = dataset.class_names[1:]
    results, tp, n_det, n_truth = [], 0, 0, 0
    predicted_names = list(truth_names)
    confusion: dict[tuple[str, str], int] = {}
    for index in tqdm(range(len(dataset)), desc="evaluating", unit="image", disable=not progress):
        image, target = dataset[index]
        pixels = (image.permute(1, 2, 0).numpy() * 255).round().astype(np.uint8)
        instances = segmenter.segment(pixels)
        image_id = int(target["image_id"])
        detections = []
        for inst in instances:
            rle = encode_rle(inst.mask)
            if inst.class_name in cat_of_name:
                left, top, right, bottom = inst.box
                results.append({"image_id": image_id, "category_id": cat_of_name[inst.class_name],
                                "bbox": [left, top, right - left, bottom - top], "score": inst.score,
                                "segmentation": rle})
            if inst.score >= min_score:
                detections.append({"name": inst.class_name, "score": inst.score, "rle": rle})
                if inst.class_name not in predicted_names:
                    predicted_names.append(inst.class_name)
        truths = [{"name": dataset.class_names[int(label)], "rle": encode_rle(mask.numpy())}
                  for label, mask in zip(target["labels"], target["masks"], strict=True)]
        n_det += len(detections)
        n_truth += len(truths)
        tp += len(match(detections, truths, iou, same_class=True))
        pairs = match(detections, truths, iou, same_class=False)
        for d, t in pairs:
            key = (truths[t]["name"], detections[d]["name"])
            confusion[key] = confusion.get(key, 0) + 1
        for d in set(range(len(detections))) - {d for d, _ in pairs}:
            key = ("background", detections[d]["name"])
            confusion[key] = confusion.get(key, 0) + 1
        for t in set(range(len(truths))) - {t for _, t in pairs}:
            key = (truths[t]["name"], "missed")
            confusion[key] = confusion.get(key, 0) + 1
    ap = {}
    for kind in ("segm", "bbox"):
        ap[kind] = {"AP": 0.0, "AP50": 0.0}
        if results:
            with contextlib.redirect_stdout(io.StringIO()), quiet_pycocotools():
                drop = "bbox" if kind == "segm" else "segmentation"  # loadRes reads the first kind it finds
                detected = coco.loadRes([{k: v for k, v in r.items() if k != drop} for r in results])
                evaluator = COCOeval(coco, detected, kind)
                evaluator.evaluate()
                evaluator.accumulate()
                evaluator.summarize()
            ap[kind] = {"AP": max(0.0, float(evaluator.stats[0])), "AP50": max(0.0, float(evaluator.stats[1]))}
    rows = [*truth_names, "background"]
    columns = [*predicted_names, "missed"]
    matrix = [[confusion.get((r, c), 0) for c in columns] for r in rows]
    report = {
        "images": len(dataset), "min_score": min_score, "iou": iou,
        "precision": tp / n_det if n_det else 0.0, "recall": tp / n_truth if n_truth else 0.0,
        "true_positives": tp, "detections": n_det, "instances": n_truth,
        "mask_AP": ap["segm"]["AP"], "mask_AP50": ap["segm"]["AP50"],
        "box_AP": ap["bbox"]["AP"], "box_AP50": ap["bbox"]["AP50"],
        "confusion": {"rows": rows, "columns": columns, "counts": matrix},
    }
    output.mkdir(parents=True, exist_ok=True)
    atomic_write(output / "evaluation.json", json.dumps(report, indent=1).encode())
    plot_confusion(report["confusion"], output / "confusion_matrix.png")
    return report


def plot_confusion(confusion: dict, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    counts = np.asarray(confusion["counts"])
    fig, ax = plt.subplots(figsize=(1.2 + 0.9 * counts.shape[1], 1.0 + 0.7 * counts.shape[0]), dpi=100)
    ax.imshow(counts, cmap="Blues")
    ax.set_xticks(range(counts.shape[1]), confusion["columns"], rotation=30, ha="right")
    ax.set_yticks(range(counts.shape[0]), confusion["rows"])
    for (r, c), value in np.ndenumerate(counts):
        ax.text(c, r, str(value), ha="center", va="center",
                color="white" if value > counts.max() / 2 else "black")
    ax.set_xlabel("predicted")
    ax.set_ylabel("true")
    ax.set_title("confusion (mask IoU >= 0.5)")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m tools.detection.evaluate", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", type=Path, required=True, help="a checkpoint of tools.detection.train")
    p.add_argument("--images", type=Path, required=True)
    p.add_argument("--annotations", type=Path, required=True, help="COCO instances JSON")
    p.add_argument("--output", type=Path, required=True, help="folder for evaluation.json and the PNG")
    p.add_argument("--min-score", type=float, default=DEFAULT_MIN_SCORE,
                   help=f"detections counted for P/R (default {DEFAULT_MIN_SCORE})")
    p.add_argument("--iou", type=float, default=0.5, help="mask IoU of a match (default 0.5)")
    p.add_argument("--device", help="cpu, cuda or cuda:N (default: CUDA when there is one)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        segmenter = load_maskrcnn(args.checkpoint, AP_MIN_SCORE, args.device)
        report = evaluate(segmenter, args.images, args.annotations, args.output, args.min_score, args.iou)
    except (WeightsUnavailable, CheckpointError, CocoDataError) as exc:
        print(f"evaluate: {exc}", file=sys.stderr)
        return 2
    print(f"{report['images']} images, {report['instances']} instances, {report['detections']} detections "
          f">= {report['min_score']}")
    print(f"precision {report['precision']:.3f}  recall {report['recall']:.3f}  (IoU >= {report['iou']})")
    print(f"mask AP {report['mask_AP']:.3f} (AP50 {report['mask_AP50']:.3f})  "
          f"box AP {report['box_AP']:.3f} (AP50 {report['box_AP50']:.3f})")
    print(f"-> {args.output / 'evaluation.json'}, {args.output / 'confusion_matrix.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
