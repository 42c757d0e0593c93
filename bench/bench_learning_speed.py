"""How long learning from the annotator takes: retraining on 5,000 verdicts, rescoring a frame's proposals.

    python bench/bench_learning_speed.py

Retraining (issue 35's target: <= 1 s, in the background after a save): what a retraining does in
``latte.learning.proposals``, the logistic regression fitted on 5,000 examples and its weight measured
(5-fold cross-validation: five fits more), median of 5.  The examples are the
features of the real frames' proposals (every labelled KITTI and Argoverse frame), repeated with a
little noise up to 5,000, each labelled kept where its rules' score is sure.

Rescoring (target: <= 5 ms added to a frame's proposals): per real frame, the features of its
proposals (computed once, with the proposals the frame cache keeps) and the model's rescoring (on
every "propose all"), medians over frames, beside the proposals' own time there.  Figures also go to
bench/results/bench_learning_speed.json.
"""

from __future__ import annotations

import time

import numpy as np
from common import figure, median_ms, real_frames

from latte.dataset import load_points
from latte.frame import prepare_frame
from latte.learning.proposals import fit, predict, trust
from latte.proposals import propose
from latte.proposals.features import proposal_features


def main() -> None:
    frames = []
    for _seq, ref in real_frames():
        if ref.label is None:
            continue
        index = prepare_frame(load_points(ref.velodyne)).index
        index.in_box  # noqa: B018 - the sorted points are built with the frame's index
        frames.append(index)
    if not frames:
        print("(no real frames: set LATTE_KITTI_DATA)")
        return
    feature_ms, rescore_ms, propose_ms, features = [], [], [], []
    model = None
    for index in frames:
        found = propose(index)
        propose_ms.append(median_ms(lambda index=index: propose(index), repeat=3, warmup=1))
        feature_ms.append(median_ms(lambda index=index, found=found: [
            proposal_features(index, p.box, p.label, p.score, p.source) for p in found], repeat=9, warmup=2))
        features.append(np.array([proposal_features(index, p.box, p.label, p.score, p.source) for p in found]))
        if model is None and len(np.vstack(features)) >= 20:
            stacked = np.vstack(features)
            model = fit(stacked, (stacked[:, 0] >= 0.5).astype(int))
        if model is not None and len(features[-1]):
            rescore_ms.append(median_ms(lambda f=features[-1], m=model: predict(m, f), repeat=9, warmup=2))
    x = np.vstack(features)
    rng = np.random.default_rng(0)
    x = x[rng.integers(0, len(x), 5000)] * rng.normal(1.0, 0.02, (5000, x.shape[1]))
    y = (x[:, 0] >= 0.5).astype(int)
    fits = []
    for _ in range(5):
        start = time.perf_counter()
        fit(x, y)
        trust(x, y)
        fits.append(time.perf_counter() - start)
    retrain = float(np.median(fits)) * 1000
    print("learning from the annotator, medians on this machine")
    print(f"  retraining on 5,000 verdicts        {retrain:8.1f} ms   (target <= 1000, in the background)")
    print(f"  rescoring a frame's proposals       {np.median(rescore_ms):8.2f} ms   (target <= 5; "
          f"{np.median([len(f) for f in features]):.0f} proposals a frame)")
    print(f"  their features, once a frame        {np.median(feature_ms):8.2f} ms   (kept with the proposals)")
    print(f"  the frame's proposals themselves    {np.median(propose_ms):8.1f} ms")
    figure("retraining on 5,000 verdicts", round(retrain, 2), unit="ms", target=1000)
    figure("rescoring a frame's proposals", round(float(np.median(rescore_ms)), 3), unit="ms", target=5)
    figure("the features of a frame's proposals", round(float(np.median(feature_ms)), 3), unit="ms")
    figure("proposals a frame", round(float(np.median(propose_ms)), 2), unit="ms")


if __name__ == "__main__":
    main()
