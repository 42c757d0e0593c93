"""Whole-frame proposals as the app serves them: computed once a frame with their features (the frame
cache keeps them), rescored by what the project learned from its annotator's verdicts
(:mod:`latte.learning.proposals`) and remembered when offered, so that the next save says which
the annotator kept."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from latte.learning.proposals import ProposalLearner
from latte.proposals import Proposal, propose
from latte.proposals.features import proposal_features


def frame_proposals(state, seq: str, ref, fusion) -> list[tuple[Proposal, np.ndarray, float]]:
    """``[(proposal, features, weight)]`` of the frame, best score first, with ``fusion`` (None: the points
    alone); ``weight`` (0-1): how much of the score what the project learned gave (0: the rules' own)."""
    served = state.frames.get(ref)
    settings = state.settings_of(seq)  # one object while the settings and the learned priors stand
    index = state.index_of(ref)

    def compute():
        return [(p, proposal_features(index, p.box, p.label, p.score, p.source))
                for p in propose(index, fusion, settings.proposals)]

    return rescored(state.proposal_learner, served.proposals(fusion, settings, compute))


def rescored(learner: ProposalLearner,
             found: list[tuple[Proposal, np.ndarray]]) -> list[tuple[Proposal, np.ndarray, float]]:
    """``found`` (proposal, features) with the scores what was learned gives, best first."""
    learner.refresh()
    if not found:
        return []
    scores, weight = learner.rescore(np.array([f for _, f in found]), np.array([p.score for p, _ in found]))
    if weight == 0.0:
        return [(p, f, 0.0) for p, f in found]
    out = [(replace(p, score=float(s)), f, weight) for (p, f), s in zip(found, scores, strict=True)]
    return sorted(out, key=lambda item: -item[0].score)
