"""Shape proposals scored by what labelled real frames taught, the rules' score one of the inputs.

The rules (:mod:`latte.proposals.scoring`) say how much a group of points looks like its class; tuned
on a few frames of one sensor, on frames they never saw they call shop windows and canopies sure and
parked cars unsure.  A logistic regression over a proposal's features
(:func:`latte.proposals.features.proposal_features`: the rules' score, where the box is, its size
against its class's prior, how its points fill it and what crowds it) was fitted on the real frames'
tuning part, whose labels say which proposals were objects of their class and which were on nothing
(``bench/train_scorer.py``; ``make scorer`` rebuilds ``scorer.json`` from ``$LATTE_KITTI_DATA``).  A
shape proposal's score is ``blend * rule + (1 - blend) * p``, ``p`` the model's probability that it
is an object of its class: half the rules' say stays, so a sensor or a scene the frames did not show
is scored no worse than by a coin.  Proposals from the camera's masks keep their own scores (the
training frames had no masks).  Where the model file is missing, was fitted on other features, or
is switched off (``ProposalConfig.learned_score``), the rules' scores stand.

A shape proposal the blend scores under the model's ``floor`` is not offered at all: every box "propose
all" adds is one the annotator keeps or deletes, and on the tuning part (each frame left out of the fit in
turn) the unsure ones below it were so rarely objects that showing them cost more deletions than the
clicks they saved (``bench/train_scorer.py`` measures the floor with the model).

The model is fitted to the rules as they scored when it was made: after changing the rules, rebuild
it (its file names the commit it was made at).
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path

import numpy as np

from latte.oneclick.index import FrameIndex
from latte.proposals.config import Proposal
from latte.proposals.features import NAMES, proposal_features
from latte.proposals.logistic import Model, predict

MODEL = Path(__file__).with_name("scorer.json")
FORMAT = "latte-proposal-scorer-1"
log = logging.getLogger(__name__)


@dataclass(frozen=True)
class LearnedScorer:
    """A logistic regression over :data:`~latte.proposals.features.NAMES` (:mod:`latte.proposals.logistic`),
    blended with the rules."""

    model: Model
    blend: float  # the rules' share of the score
    about: dict  # where it was fitted: data, examples, commit
    floor: float = 0.0  # shape proposals scored lower are not offered

    def probability(self, features: np.ndarray) -> np.ndarray:
        """(N,) the model's probability that each of (N, F) ``features``' proposals is an object of its class."""
        return predict(self.model, features)

    def rescore(self, index: FrameIndex, proposals: list[Proposal]) -> list[Proposal]:
        """``proposals`` with their shape proposals' scores blended with the model's, best score first;
        the shape proposals scored under ``floor`` left out."""
        shaped = [i for i, p in enumerate(proposals) if p.source == "shape"]
        if not shaped:
            return list(proposals)
        features = np.array([proposal_features(index, proposals[i].box, proposals[i].label, proposals[i].score,
                                               proposals[i].source) for i in shaped])
        p = self.probability(features)
        out = list(proposals)
        for i, q in zip(shaped, p, strict=True):
            rule = out[i].score
            out[i] = replace(out[i], score=float(self.blend * rule + (1.0 - self.blend) * q), rule_score=rule)
        out = [p for p in out if p.source != "shape" or p.score >= self.floor]
        return sorted(out, key=lambda x: -x.score)

    def to_json(self) -> dict:
        mean, scale, coef, intercept = self.model
        return {"format": FORMAT, "features": list(NAMES), "mean": mean.tolist(), "scale": scale.tolist(),
                "coef": coef.tolist(), "intercept": intercept, "blend": self.blend, "floor": self.floor,
                "about": self.about}

    @classmethod
    def from_json(cls, doc: dict) -> LearnedScorer:
        """The scorer ``doc`` holds; ValueError where it is not one, or was fitted on other features."""
        if not isinstance(doc, dict) or doc.get("format") != FORMAT:
            raise ValueError(f"not a proposal scorer of format {FORMAT}")
        if doc.get("features") != list(NAMES):
            raise ValueError("fitted on other features than latte.proposals.features computes: rebuild it "
                             "(make scorer)")
        arrays = [np.asarray(doc[k], dtype=np.float64) for k in ("mean", "scale", "coef")]
        if any(a.shape != (len(NAMES),) or not np.all(np.isfinite(a)) for a in arrays) or np.any(arrays[1] <= 0):
            raise ValueError("its mean, scale and coef are not one finite number per feature (scale > 0)")
        blend, intercept, floor = float(doc["blend"]), float(doc["intercept"]), float(doc.get("floor", 0.0))
        if not (0.0 <= blend <= 1.0 and np.isfinite(intercept)):
            raise ValueError("its blend is not in [0, 1] or its intercept is not finite")
        if not 0.0 <= floor <= 1.0:
            raise ValueError("its floor is not in [0, 1]")
        return cls((*arrays, intercept), blend, dict(doc.get("about", {})), floor)


@lru_cache(maxsize=4)
def load_scorer(path: Path = MODEL) -> LearnedScorer | None:
    """The scorer saved at ``path`` (the shipped one by default), or None (logged) where there is none usable."""
    try:
        return LearnedScorer.from_json(json.loads(Path(path).read_text()))
    except FileNotFoundError:
        log.warning("no proposal scorer at %s: proposals are scored by the rules alone", path)
    except (ValueError, KeyError, TypeError) as error:
        log.warning("the proposal scorer at %s is unusable (%s): proposals are scored by the rules alone", path, error)
    return None
