"""Fit the shape proposals' learned scorer (latte/proposals/scorer.json) on the real frames' tuning part.

    python bench/train_scorer.py [--out PATH] [--check]      (or: make scorer)

Examples (issue 32, item 4).  On every tuning frame (``latte.evaluation.split_of``: the first eight
KITTI object frames, Argoverse sweep 0, the raw drive's reference frames) the rules propose as
"propose all" does (``ProposalConfig.learned_score`` off), and each shape proposal in the labels' scope
(``effort_real``'s: the camera's view for KITTI, 40 m for the reference) is an example:
  positive  an object of its class group (vehicle, pedestrian, cyclist) lies under it, BEV IoU >= 0.5
            with a label (a loose box still says "here is a car": its tightness is one-click's work);
  negative  it stands on nothing labelled and in no DontCare region (effort_real costs it an action
            when it is sure);
  neither   otherwise (on a DontCare region, a Misc, a label of another group): left out.
The report part is never read.  The features are ``latte.proposals.features.NAMES`` (the rules' score
one of them); the model is scikit-learn's logistic regression on standardised features, C = 3, each
verdict weighed as a whole, and the score blends rules and model half and half: of the settings tried
(C 0.03-10, weighed or not, blend 0-0.75), the one that made the fewest mistakes at the sure score
when each tuning frame was left out in turn (17 of 125, the rules 24; ``--check`` prints that count
for the settings chosen, and the rules').
The floor (shape proposals scored under it are not offered) is measured the same way: with each tuning
frame left out of the fit in turn, the score under which hiding the proposals costs the fewest actions,
a negative shown costing one (a deletion) and a positive hidden one (a click), of 0, 0.05, ... up to the
sure score (ties: the lowest).
Rebuild after changing the proposal rules: the model is fitted to their scores.
"""

from __future__ import annotations

import argparse
import datetime
import json
import subprocess
from collections import Counter
from dataclasses import replace
from pathlib import Path

import numpy as np
from common import KITTI_DATA, REPO
from effort_real import GROUPS, costs
from effort_real import frames as effort_frames

from latte.atomic import atomic_write
from latte.frame import prepare_frame
from latte.geometry import bev_iou
from latte.proposals import propose
from latte.proposals.config import DEFAULT_PROPOSALS, SURE_SCORE
from latte.proposals.features import NAMES, proposal_features
from latte.proposals.learned import MODEL, LearnedScorer
from latte.proposals.logistic import fit as fit_logistic

C = 3.0
BALANCED = True  # each verdict weighs as a whole (48 positives, 77 negatives)
BLEND = 0.5
RULES = replace(DEFAULT_PROPOSALS, learned_score=False)


def examples():
    """(frame keys (N,), data set names (N,), features (N, F), verdicts (N,)) of the tuning part's proposals."""
    keys, sets, rows, verdicts = [], [], [], []
    for name, part, frame_id, points, labels, in_scope in effort_frames(None):
        if part != "tuning":
            continue
        index = prepare_frame(points).index
        for p in propose(index, config=RULES):
            if p.source != "shape" or not in_scope(p.box)[0]:
                continue
            if any(lab.group and GROUPS.get(p.label) == lab.group and bev_iou(p.box, lab.box) >= 0.5 for lab in labels):
                verdict = 1
            elif costs(p, labels, in_scope):
                verdict = 0
            else:
                continue
            keys.append(f"{name}/{frame_id}")
            sets.append(name)
            rows.append(proposal_features(index, p.box, p.label, p.score, p.source))
            verdicts.append(verdict)
    return np.array(keys), np.array(sets), np.array(rows), np.array(verdicts)


def fit(features: np.ndarray, verdicts: np.ndarray, about: dict) -> LearnedScorer:
    return LearnedScorer(fit_logistic(features, verdicts, c=C, balanced=BALANCED), BLEND, about)


def left_out(keys: np.ndarray, features: np.ndarray, verdicts: np.ndarray) -> np.ndarray:
    """(N,) each example's model probability from a model fitted with its frame left out."""
    held = np.zeros(len(verdicts))
    for key in np.unique(keys):
        out = keys == key
        held[out] = fit(features[~out], verdicts[~out], {}).probability(features[out])
    return held


def choose_floor(scores: np.ndarray, verdicts: np.ndarray) -> tuple[float, int]:
    """The floor (see the module's text) for the (N,) ``scores`` of examples with ``verdicts``, and its cost."""
    costs = []
    for floor in np.round(np.arange(0.0, SURE_SCORE + 1e-9, 0.05), 2):
        shown = scores >= floor
        costs.append((int(np.count_nonzero(shown & (verdicts == 0)) + np.count_nonzero(~shown & (verdicts == 1))),
                      float(floor)))
    cost, floor = min(costs)
    return floor, cost


def mistakes(scores: np.ndarray, verdicts: np.ndarray) -> int:
    """Negatives scored sure and positives scored unsure."""
    sure = scores >= SURE_SCORE
    return int(np.count_nonzero(sure & (verdicts == 0)) + np.count_nonzero(~sure & (verdicts == 1)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default=str(MODEL), help="where the model goes (default: the shipped one)")
    parser.add_argument("--check", action="store_true",
                        help="also count the mistakes with each tuning frame left out in turn")
    args = parser.parse_args()
    if not KITTI_DATA.is_dir():
        raise SystemExit(f"real data not found at {KITTI_DATA}; set LATTE_KITTI_DATA")
    keys, sets, features, verdicts = examples()
    counts = {f"{name} {'positive' if v else 'negative'}": n
              for (name, v), n in sorted(Counter(zip(sets.tolist(), verdicts.tolist(), strict=True)).items())}
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO, capture_output=True,
                                text=True).stdout.strip() or "unknown"
    except OSError:  # no git: not a checkout's commit to name
        commit = "unknown"
    about = {"data": "the real frames' tuning part (latte.evaluation.TUNING_FRAMES and the raw drive's "
                     "reference frames)", "examples": counts, "C": C, "balanced": BALANCED, "commit": commit,
             "date": datetime.date.today().isoformat()}
    rules = features[:, NAMES.index("rule_score")]
    held = BLEND * rules + (1 - BLEND) * left_out(keys, features, verdicts)
    floor, cost = choose_floor(held, verdicts)
    scorer = replace(fit(features, verdicts, about), floor=floor)
    print(f"{len(verdicts)} examples from {len(set(keys.tolist()))} frames: {counts}")
    print(f"mistakes at the sure score on the examples: rules {mistakes(rules, verdicts)}, "
          f"learned {mistakes(BLEND * rules + (1 - BLEND) * scorer.probability(features), verdicts)} "
          f"(of {len(verdicts)}; fitted on them)")
    shown_all = int(np.count_nonzero(verdicts == 0))
    print(f"floor {floor:.2f}: with each frame left out, {cost} actions for the examples' boxes "
          f"({shown_all} with every proposal offered)")
    if args.check:
        print(f"each frame left out in turn: rules {mistakes(rules, verdicts)}, "
              f"learned {mistakes(held, verdicts)}")
    for name, weight in sorted(zip(NAMES, scorer.model[2], strict=True), key=lambda t: -abs(t[1]))[:8]:
        print(f"    {name:22s} {weight:+.2f}")
    atomic_write(Path(args.out), (json.dumps(scorer.to_json(), indent=1) + "\n").encode())
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
