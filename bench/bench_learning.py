"""What the size priors learned from an annotator's checked boxes give on frames they were not learned on.

    python bench/bench_learning.py [--verbose]

Protocol (issue 35).  The labels of the "learn" frames are saved as an annotator's checked boxes
(verified; a track counts once: ``latte.learning``), and the priors are learned from them as the
app learns them.  On the other frames every labelled Car, Van, Truck, Pedestrian or Cyclist with
30 points or more (40 for the synthetic scenes) is one-clicked at the non-ground point nearest its
centre, no class given (``latte.evaluation``'s protocol), once with the default priors (KITTI's)
and once with the learned ones, on the same index.  Printed per data set and class: the objects
learned from and the learned size, the objects measured, one-click's mean BEV IoU and its mean
size error (the mean of |dl|, |dw|, |dh| in metres over the boxes fitted), default -> learned.

Data sets, learn -> measure:
  KITTI object frames: the tuning part -> the report part, and the report part -> the tuning part
  Argoverse: sweep 0 -> sweeps 1 and 2 (another sensor; its own label sizes)
  raw drive: hand-checked reference frame 0 -> frames 10 and 20 (its sedans are 4.6-4.7 m long)
  synthetic: scenes whose objects are not KITTI-sized (cars 4.8 x 1.95 x 1.45 m, pedestrians
    0.5 x 0.5 x 1.65 m), 20 verified objects of a class -> other scenes (issue 35's target: the
    size error of that class halves)

Then the proposals (issue 35's other half), on the same KITTI and Argoverse parts: on the learn
frames an annotator proposes all, keeps the sure and unsure proposals that are right for a label
(``effort_real``'s test: class group, BEV IoU, heading) and deletes those on nothing labelled in
the labels' scope; the project learns its priors and which proposals it keeps
(``latte.learning.proposals``) from that work.  On the other frames ``effort_real``'s objects per
action are counted without and with what was learned (the learned priors and the rescored
proposals), with the examples' counts (target: with >= 1.5x without).

Figures also go to bench/results/bench_learning.json.
"""

from __future__ import annotations

import argparse
import tempfile
from collections import defaultdict
from dataclasses import replace

import numpy as np
from common import figure
from effort_real import _right, costs, paired
from effort_real import frames as effort_frames

from latte.annotation import BoxAnnotation
from latte.frame import prepare_frame
from latte.geometry import bev_iou
from latte.labels.classes import class_of
from latte.learning import learn_priors, measurements
from latte.learning.proposals import ProposalLearner
from latte.oneclick import SIZE_PRIORS, NoObjectError, one_click
from latte.proposals import propose
from latte.proposals.features import proposal_features
from latte.store import AnnotationStore
from latte.synthetic import make_scene

CLASSES = ("Car", "Van", "Truck", "Pedestrian", "Cyclist")
SYNTHETIC_SIZES = {"Car": (4.8, 1.95, 1.45), "Pedestrian": (0.5, 0.5, 1.65)}
VERBOSE = False


_INDICES: dict[int, object] = {}


def index_of(points: np.ndarray):
    """The frame's one-click index, built once for both parts of the bench (the default priors in force)."""
    if id(points) not in _INDICES:
        _INDICES[id(points)] = (points, prepare_frame(points).index)  # the points held: their id stays theirs
    return _INDICES[id(points)][1].use_priors(SIZE_PRIORS)


def classed(item) -> tuple[np.ndarray, list]:
    """An ``effort_real`` frame as ``(points, [(class, box)])``: its labels of a class (DontCare left out there)."""
    _, _, _, points, labels, _ = item
    return points, [(class_of(lab.kind), lab.box) for lab in labels if class_of(lab.kind)]


def learned_from(frames: list[tuple[np.ndarray, list]]) -> dict:
    """The priors learned from these frames' labels saved as verified boxes, each its own object (the
    learn parts here hold one frame of a recording, or unrelated frames)."""
    found = []
    for k, (_, labels) in enumerate(frames):
        boxes = [BoxAnnotation(f"{k}-{i}", box, label, verified=True) for i, (label, box) in enumerate(labels)]
        found += measurements("project", boxes)
    return learn_priors(found)


def measure(frames: list, learned: dict, min_points: int, rows: dict, name: str) -> None:
    """One-click every counted label of ``frames`` with the default and the learned priors."""
    priors = {**SIZE_PRIORS, **{k: v.size for k, v in learned.items()}}
    for points, labels in frames:
        index = index_of(points)
        xyz = index.object_xyz
        for label, box in labels:
            if label not in CLASSES or np.count_nonzero(box.contains(points)) < min_points or not len(xyz):
                continue
            click = xyz[np.argmin(np.linalg.norm(xyz - np.asarray(box.center), axis=1))]
            got = []
            for use in (SIZE_PRIORS, priors):
                index.use_priors(use)
                try:
                    fitted = one_click(index, click).box
                except NoObjectError:
                    got.append((0.0, None))
                    continue
                got.append((bev_iou(fitted, box), float(np.mean(np.abs(np.subtract(fitted.size, box.size))))))
            index.use_priors(SIZE_PRIORS)
            rows[(name, label)].append(got)
            if VERBOSE:
                print(f"  {name:<28} {label:<10} bev {got[0][0]:.2f} -> {got[1][0]:.2f}")


def synthetic(rows: dict, learned_rows: dict) -> None:
    name = "synthetic (not KITTI-sized)"
    learn, seed = [], 0
    while seed < 60 and min(sum(1 for _, labels in learn for c, _ in labels if c == k) for k in SYNTHETIC_SIZES) < 20:
        scene = make_scene(seed, sizes=SYNTHETIC_SIZES)
        learn.append((scene.points, [(o.label, o.box) for o in scene.objects if o.is_object]))
        seed += 1
    # 20 objects of each class, as an annotator verifies them
    kept, frames = defaultdict(int), []
    for points, labels in learn:
        mine = []
        for c, b in labels:
            if kept[c] < 20:
                kept[c] += 1
                mine.append((c, b))
        frames.append((points, mine))
    learned = learned_from(frames)
    learned_rows[name] = learned
    evaluate = [(s.points, [(o.label, o.box) for o in s.objects if o.is_object])
                for s in (make_scene(100 + k, sizes=SYNTHETIC_SIZES) for k in range(16))]
    measure(evaluate, learned, 40, rows, name)


def main() -> None:
    global VERBOSE
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--verbose", action="store_true", help="print every box")
    VERBOSE = parser.parse_args().verbose
    rows: dict[tuple[str, str], list] = defaultdict(list)
    learned_rows: dict[str, dict] = {}
    plans = learn_plans(list(effort_frames(None)))  # every real frame, read once for both parts
    for name, (learn, measured, _) in plans.items():
        learned_rows[name] = learned = learned_from([classed(item) for item in learn])
        measure([classed(item) for item in measured], learned, 30, rows, name)
    synthetic(rows, learned_rows)
    effort_rows = {name: _learn_then_measure(learn, measured, learned_rows[name])
                   for name, (learn, measured, proposals) in plans.items() if proposals}

    print("size priors learned from checked boxes, one-click default -> learned (no class given)")
    print(f"  {'data':<31}{'class':<11}{'learned from':>13}  {'learned size':<18}{'n':>4}"
          f"{'BEV IoU':>16}{'size error m':>16}")
    for (name, label), got in sorted(rows.items()):
        prior = learned_rows.get(name, {}).get(label)
        a = np.array([[g[0][0], g[1][0]] for g in got])
        err = np.array([[g[0][1], g[1][1]] for g in got if g[0][1] is not None and g[1][1] is not None])
        size = "x".join(f"{v:.2f}" for v in prior.size) if prior else "(default)"
        e0, e1 = (err.mean(axis=0) if len(err) else (float("nan"), float("nan")))
        print(f"  {name:<31}{label:<11}{prior.objects if prior else 0:>13}  {size:<18}{len(a):>4}"
              f"{a[:, 0].mean():>8.3f} ->{a[:, 1].mean():>6.3f}{e0:>8.3f} ->{e1:>6.3f}")
        figure(f"{name} / {label}: BEV IoU default, learned; size error default, learned; n; learned from",
               [round(float(a[:, 0].mean()), 4), round(float(a[:, 1].mean()), 4), round(float(e0), 4),
                round(float(e1), 4), len(a), prior.objects if prior else 0])

    print("objects per action on the frames not learned from, without -> with what was learned")
    print(f"  {'data':<31}{'objects':>8}{'without':>9}{'with':>7}{'ratio':>7}  kept / deleted  learned weight")
    for name, (objects, without, with_, counts, weight) in effort_rows.items():
        a, b = objects / max(without, 1), objects / max(with_, 1)
        print(f"  {name:<31}{objects:>8}{a:>9.2f}{b:>7.2f}{b / a:>7.2f}  {counts[0]:>4} / {counts[1]:<7}  {weight:.2f}")
        figure(f"{name}: objects per action without, with; ratio; examples kept, deleted; weight",
               [round(a, 3), round(b, 3), round(b / a, 3), *counts, round(weight, 3)], target=1.5)


def effort(proposals, labels, in_scope) -> tuple[int, int]:
    """(objects counted, actions) of a frame's proposals, as ``effort_real`` counts them."""
    sure = [p for p in proposals if p.score >= 0.5 and in_scope(p.box)[0]]
    counted = [lab for lab in labels if lab.counts and in_scope(lab.box)[0]]
    pairs = paired(sure, counted)
    used = {i for i, _ in pairs}
    false = sum(1 for i, p in enumerate(sure) if i not in used and costs(p, labels, in_scope))
    return len(counted), len(counted) - len(pairs) + false


def _annotate(learner, store, k: int, index, proposals, labels, in_scope) -> None:
    """An annotator's work on a frame proposed all: the right proposals kept, those on nothing deleted."""
    offered = [(BoxAnnotation(f"{k}-{i}", p.box, p.label, source="auto"),
                proposal_features(index, p.box, p.label, p.score, p.source)) for i, p in enumerate(proposals)]
    learner.remember("project", f"{k:06d}", offered)
    kept, deleted = [], []
    for (box, _), p in zip(offered, proposals, strict=True):
        inside = in_scope(p.box)[0]
        if any(_right(p, lab) for lab in labels if lab.group):
            kept.append(BoxAnnotation(box.id, box.box, box.label, source="auto", verified=True))
        elif inside and costs(p, labels, in_scope):
            deleted.append(box)
    store.save("project", f"{k:06d}", 0, kept, deleted=deleted)


def learn_plans(frames: list) -> dict[str, tuple[list, list, bool]]:
    """``{name: (frames learned from, frames measured, whether the proposals are measured too)}`` of the
    ``effort_real`` frames: KITTI's parts both ways, Argoverse's first sweep for the other two, the raw
    drive's first reference frame for its others (its size priors only)."""
    by_part = defaultdict(list)
    for item in frames:
        by_part[(item[0], item[1])].append(item)
    plans = {}
    for source, target in (("tuning", "report"), ("report", "tuning")):
        if by_part.get(("KITTI", source)) and by_part.get(("KITTI", target)):
            plans[f"KITTI {source} -> {target}"] = (by_part[("KITTI", source)], by_part[("KITTI", target)], True)
    argo = sorted(by_part.get(("Argoverse", "tuning"), []) + by_part.get(("Argoverse", "report"), []),
                  key=lambda item: item[2])
    if len(argo) > 1:
        plans["Argoverse sweep 0 -> 1, 2"] = (argo[:1], argo[1:], True)
    raw = sorted(by_part.get(("raw reference", "tuning"), []), key=lambda item: item[2])
    if len(raw) > 1:
        plans[f"raw drive {raw[0][2]} -> others"] = (raw[:1], raw[1:], False)
    return plans


def _learn_then_measure(learn: list, measure_on: list, learned: dict) -> tuple:
    """``(objects, actions without, actions with, (kept, deleted examples), the learned weight)``: the
    annotator's work on ``learn`` (its priors ``learned``), then objects per action on ``measure_on``."""
    with tempfile.TemporaryDirectory() as folder:
        store = AnnotationStore(folder)
        learner = ProposalLearner(store, lambda: ["project"], background=False)
        priors = {**SIZE_PRIORS, **{k: v.size for k, v in learned.items()}}
        for k, (_, _, _, points, labels, in_scope) in enumerate(learn):
            index = index_of(points)
            _annotate(learner, store, k, index, propose(index), labels, in_scope)
        learner.refresh()
        objects = without = with_ = 0
        for _, _, _, points, labels, in_scope in measure_on:
            index = index_of(points)
            n, a = effort(propose(index), labels, in_scope)
            index.use_priors(priors)
            found = propose(index)
            features = np.array([proposal_features(index, p.box, p.label, p.score, p.source) for p in found])
            scores, _ = learner.rescore(features, np.array([p.score for p in found]))
            _, b = effort([replace(p, score=float(s)) for p, s in zip(found, scores, strict=True)], labels, in_scope)
            objects, without, with_ = objects + n, without + a, with_ + b
        return objects, without, with_, learner.counts, learner.weight


if __name__ == "__main__":
    main()
