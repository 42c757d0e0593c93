"""What an annotator saves on real labelled frames: objects per action, per data set and part.

    python bench/effort_real.py [--verbose] [--frames N] [--rules]

Every labelled real frame there is: KITTI object frames, the Argoverse sweeps (another sensor),
the raw drive's hand-checked reference frames (tests/fixtures/raw_reference), each in its part
(``latte.evaluation.split_of``: the tuning part is what rules may be tuned on, the report part is
measured only).  Whole-frame proposals from the points alone, as "propose all" gives them (their
scores learned from the tuning part, ``latte.proposals.learned``; ``--rules``: the rules' alone).

Protocol (issue 32).  A labelled Car, Van, Truck, Pedestrian or Cyclist with 30 points or more
counts; it costs one action unless a sure proposal (score >= 0.5) is right for it: the same
group (vehicle, pedestrian, cyclist), BEV IoU >= 0.7 for vehicles and >= 0.5 for people (KITTI's
bars), and for vehicles a heading within 30 degrees of the label's, its direction included.
Proposals and labels are paired one to one.  A sure proposal on nothing labelled costs one action
(one on a DontCare region, a Misc, a sitting person, an object under 30 points or a label that is
not a class is free).  Where the labels cover only the camera's view (KITTI; the reference also
only within 40 m) only proposals there count.  Objects per action = counted objects / actions.

Also printed: car recall at BEV IoU 0.5 (any sure or unsure proposal), the precision of sure
proposals, pedestrian recall, and the share of right-class vehicle proposals (BEV >= 0.5) and of
one-click vehicle boxes (the non-ground point nearest the label's centre, no class given) that
face within 30 degrees of the label, direction included.  Figures also go to
bench/results/effort_real.json.
"""

from __future__ import annotations

import argparse
import math
from collections import defaultdict
from dataclasses import dataclass, replace

import numpy as np
from common import KITTI_DATA, figure, label_box
from scipy.optimize import linear_sum_assignment

from latte.dataset import Dataset, load_calibration, load_points
from latte.evaluation import RAW_REFERENCE, facing_error, reference_frames, split_of
from latte.frame import prepare_frame
from latte.geometry import Box3D, bev_iou
from latte.labels.classes import class_of
from latte.labels.kitti import read_label_file
from latte.oneclick import NoObjectError, one_click
from latte.proposals import ProposalConfig, propose
from latte.proposals.config import DEFAULT_PROPOSALS

GROUPS = {"Car": "vehicle", "Van": "vehicle", "Truck": "vehicle", "Pedestrian": "pedestrian", "Cyclist": "cyclist"}
SETS = {"object-training": "KITTI", "argoverse-training": "Argoverse", "2011_09_26_drive_unknown_sync": "raw reference"}
MIN_POINTS = 30
TARGETS = {"KITTI / report": 3.0, "Argoverse / report": 2.5}  # issue 32's
VERBOSE = False


@dataclass
class Label:
    group: str | None  # vehicle, pedestrian, cyclist; None: not a target class (free to propose on)
    kind: str
    box: Box3D
    points: int

    @property
    def counts(self) -> bool:
        return self.group is not None and self.points >= MIN_POINTS


def frames(limit):
    """(data set, part, frame id, points, labels, dontcare regions, in_scope(box) -> bool)."""
    dataset = Dataset.discover(KITTI_DATA)
    for seq_id in ("object-training", "argoverse-training"):
        if seq_id not in dataset.sequences:
            continue
        refs = dataset.sequence(seq_id).frames
        for ref in refs[:limit] if limit else refs:
            points = load_points(ref.velodyne)
            calib = load_calibration(ref)
            objects = read_label_file(ref.label)
            labels = []
            for o in objects:
                if o.is_dontcare:
                    continue
                box = label_box(seq_id, o, calib)  # Argoverse's lowered (common.CENTRE_AS_BOTTOM)
                label = class_of(o.type)
                labels.append(Label(GROUPS.get(label), o.type, box, int(np.count_nonzero(box.contains(points)))))
            dontcare = [o.bbox for o in objects if o.is_dontcare]
            camera_only = ref.image is not None  # KITTI labels the camera's view; Argoverse all round
            yield (SETS[seq_id], split_of(seq_id, ref.frame_id), ref.frame_id, points, labels,
                   _scope(calib, dontcare, camera_only, None))
    seq_id = "2011_09_26_drive_unknown_sync"
    if seq_id in dataset.sequences:
        seq = dataset.sequence(seq_id)
        for frame_id, refs in reference_frames(RAW_REFERENCE / f"{seq_id}.json").items():
            ref = seq.frame(frame_id)
            points = load_points(ref.velodyne)
            labels = [Label(GROUPS.get(k), k, b, int(np.count_nonzero(b.contains(points)))) for k, b in refs]
            yield (SETS[seq_id], "tuning", frame_id, points, labels, _scope(load_calibration(ref), [], True, 40.0))


def _scope(calib, dontcare, camera_only, max_range):
    width, height = calib.image_size or (1242, 375)

    def in_scope(box: Box3D) -> tuple[bool, bool]:
        """(counted at all, in a DontCare region)."""
        if max_range is not None and math.hypot(*box.center[:2]) > max_range:
            return False, False
        if not camera_only:
            return True, False
        uv, depth = calib.project_velo(np.array([box.center]))
        u, v = uv[0]
        if not (depth[0] > 0 and 0 <= u < width and 0 <= v < height):
            return False, False
        return True, any(l <= u <= r and t <= v <= b for l, t, r, b in dontcare)

    return in_scope


def _right(proposal, label: Label) -> bool:
    if GROUPS.get(proposal.label) != label.group:
        return False
    if bev_iou(proposal.box, label.box) < (0.7 if label.group == "vehicle" else 0.5):
        return False
    return label.group != "vehicle" or facing_error(proposal.box.yaw, label.box.yaw) <= 30


def paired(sure: list, counted: list[Label]) -> list[tuple[int, int]]:
    """One to one, ``(i, j)``: the sure proposals right for the counted labels, the best overlaps paired."""
    if not (sure and counted):
        return []
    gain = np.array([[bev_iou(p.box, lab.box) if _right(p, lab) else 0.0 for lab in counted] for p in sure])
    return [(i, j) for i, j in zip(*linear_sum_assignment(-gain), strict=True) if gain[i, j] > 0]


def costs(proposal, labels: list[Label], in_scope) -> bool:
    """Whether a sure proposal paired with no label costs an action: it is on nothing labelled and in no
    DontCare region (on a label it is a miss counted there, or a free one)."""
    return not _on_something(proposal.box, labels) and not in_scope(proposal.box)[1]


def _on_something(box: Box3D, labels: list[Label]) -> bool:
    return any(bev_iou(box, lab.box) > 0.1 or lab.box.contains(np.array([[*box.center, 0.0]]))[0]
               for lab in labels)


def measure(limit=None, config: ProposalConfig = DEFAULT_PROPOSALS) -> dict:
    stats = defaultdict(lambda: defaultdict(float))
    misses = defaultdict(list)
    lifts = defaultdict(list)
    for name, part, frame_id, points, labels, in_scope in frames(limit):
        key = (name, part)
        s = stats[key]
        index = prepare_frame(points).index
        proposals = propose(index, config=config)
        scoped = [(p, *in_scope(p.box)) for p in proposals]
        sure = [p for p, inside, _ in scoped if inside and p.score >= 0.5]
        counted = [lab for lab in labels if lab.counts and in_scope(lab.box)[0]]
        s["frames"] += 1
        s["objects"] += len(counted)
        lifts[key] += [label_lift(points, lab.box) for lab in counted if lab.group == "vehicle"]
        # one to one: the right sure proposals for the counted labels
        pairs = paired(sure, counted)
        used = {i for i, _ in pairs}
        found = {j for _, j in pairs}
        for j, lab in enumerate(counted):
            if j not in found:
                s["actions"] += 1
                best = max(proposals, key=lambda p, lab=lab: bev_iou(p.box, lab.box), default=None)
                why = _why(best, lab)
                s[f"miss: {why}"] += 1
                misses[key].append(f"{frame_id} {lab.kind:<10} {lab.points:5d} pts at "
                                   f"{math.hypot(*lab.box.center[:2]):4.1f} m: {why}")
        for i, p in enumerate(sure):
            if i in used:
                continue
            if not costs(p, labels, in_scope):
                continue  # on a label (a miss counted above, or a free one) or a DontCare region
            s["actions"] += 1
            s["false sure"] += 1
            misses[key].append(f"{frame_id} sure {p.label} ({p.score:.2f}) at "
                               f"{math.hypot(*p.box.center[:2]):4.1f} m on nothing labelled")
        # recall and precision as bench_proposals counts them, and the heading's direction
        for lab in counted:
            near = [p for p, inside, _ in scoped if inside and bev_iou(p.box, lab.box) >= 0.5]
            if lab.kind == "Car":
                s["cars"] += 1
                s["cars found"] += bool(near)
            if lab.group == "pedestrian":
                s["pedestrians"] += 1
                s["pedestrians found"] += bool(near)
            same = [p for p in near if GROUPS.get(p.label) == "vehicle"]
            if lab.group == "vehicle" and same:
                best = max(same, key=lambda p, lab=lab: bev_iou(p.box, lab.box))
                s["vehicle proposals"] += 1
                s["vehicle proposals facing right"] += facing_error(best.box.yaw, lab.box.yaw) <= 30
        s["sure"] += len(sure)
        s["sure right"] += sum(1 for p in sure if _on_something(p.box, [lab for lab in labels if lab.group]))
        xyz = index.object_xyz
        for lab in counted:
            if lab.group != "vehicle" or not len(xyz):
                continue
            click = xyz[np.argmin(np.linalg.norm(xyz - np.asarray(lab.box.center), axis=1))]
            try:
                box = one_click(index, click).box
            except NoObjectError:
                continue
            if bev_iou(box, lab.box) >= 0.5:
                s["one-click vehicles"] += 1
                s["one-click vehicles facing right"] += facing_error(box.yaw, lab.box.yaw) <= 30
    for key, found in lifts.items():
        stats[key]["label lift"] = float(np.median(found)) if found else 0.0
    return {f"{name} / {part}": {k: v for k, v in sorted(s.items())} for (name, part), s in stats.items()}, misses


def label_lift(points: np.ndarray, box: Box3D) -> float:
    """How far (m) a label box's bottom lies over the lowest of the points in its footprint (their 2nd
    percentile: the ground under it): a few centimetres for labels whose bottom is the object's.  Measured
    on vehicles, whose footprint shows the ground around them (a pedestrian behind a parked car shows
    its waist down to nothing)."""
    column = Box3D(box.center, (box.size[0], box.size[1], 40.0), box.yaw).contains(points)
    return float(box.bottom_z - np.percentile(points[column, 2], 2)) if column.any() else 0.0


def _why(best, lab: Label) -> str:
    if best is None or bev_iou(best.box, lab.box) < 0.1:
        return "no proposal"
    if GROUPS.get(best.label) != lab.group:
        return f"proposed as {best.label}"
    if best.score < 0.5:
        return "unsure"
    if bev_iou(best.box, lab.box) < (0.7 if lab.group == "vehicle" else 0.5):
        return "loose box"
    return "faces the other way"


def _share(a, b) -> str:
    return f"{a / b:.2f} ({int(a)}/{int(b)})" if b else "n/a"


def main() -> None:
    global VERBOSE
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--verbose", action="store_true", help="list every miss")
    parser.add_argument("--frames", type=int, default=None, metavar="N",
                        help="the first N frames of each labelled set only (default: all)")
    parser.add_argument("--rules", action="store_true", help="score proposals by the rules alone (no learned score)")
    args = parser.parse_args()
    VERBOSE = args.verbose
    if not KITTI_DATA.is_dir():
        print(f"(real data not found at {KITTI_DATA}; set LATTE_KITTI_DATA)")
        return
    config = replace(DEFAULT_PROPOSALS, learned_score=not args.rules)
    figures, misses = measure(args.frames, config)
    for key, s in figures.items():
        actions = max(s.get("actions", 0), 1)
        print(f"{key}: {int(s['frames'])} frames, {int(s['objects'])} objects, {int(s.get('actions', 0))} actions: "
              f"{s['objects'] / actions:.2f} objects per action")
        print(f"    car recall {_share(s.get('cars found', 0), s.get('cars', 0))}, sure proposals on labelled "
              f"objects {_share(s.get('sure right', 0), s.get('sure', 0))}, pedestrian recall "
              f"{_share(s.get('pedestrians found', 0), s.get('pedestrians', 0))}")
        print(f"    vehicles facing within 30 deg, direction included: proposals "
              f"{_share(s.get('vehicle proposals facing right', 0), s.get('vehicle proposals', 0))}, one-click "
              f"{_share(s.get('one-click vehicles facing right', 0), s.get('one-click vehicles', 0))}")
        print(f"    vehicle labels' bottoms over their footprints' lowest points: median {s['label lift']:.2f} m")
        kinds = {k: int(v) for k, v in s.items() if k.startswith("miss") or k == "false sure"}
        print(f"    actions: {kinds}")
        if VERBOSE:
            for line in misses[tuple(key.split(" / "))]:
                print(f"      {line}")
        figure(f"{key}: objects per action", round(s["objects"] / actions, 3), target=TARGETS.get(key))
        figure(f"{key}: counts", {k: round(v, 3) for k, v in s.items()})


if __name__ == "__main__":
    main()
