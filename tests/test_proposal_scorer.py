"""Shape proposals scored by what labelled real frames taught (latte.proposals.learned)."""

from __future__ import annotations

import json
import logging
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from latte.frame import prepare_frame
from latte.geometry import bev_iou
from latte.proposals import propose
from latte.proposals.config import DEFAULT_PROPOSALS
from latte.proposals.features import NAMES, proposal_features
from latte.proposals.learned import MODEL, LearnedScorer, load_scorer
from latte.synthetic import make_scene

REPO = Path(__file__).resolve().parents[1]
RULES = replace(DEFAULT_PROPOSALS, learned_score=False)


def test_the_shipped_scorer_loads_and_says_what_it_was_fitted_on():
    scorer = load_scorer()
    assert scorer is not None
    assert 0.0 < scorer.blend < 1.0
    examples = scorer.about["examples"]
    # Both verdicts from both object sets of the tuning part, and the raw drive's reference
    assert {"KITTI positive", "KITTI negative", "Argoverse positive", "Argoverse negative",
            "raw reference positive"} <= set(examples)
    assert all(n > 0 for n in examples.values())


def test_a_shape_proposal_scores_the_rules_and_the_model_blended():
    """The boxes the rules propose, each shape proposal's score blend * rule + (1 - blend) * p, p the
    model's probability from the proposal's features on the frame's index; those it scores under the
    model's floor are not offered."""
    index = prepare_frame(make_scene(3).points).index
    scorer = load_scorer()
    rules = propose(index, config=RULES)
    learned = propose(index)
    assert len(rules) >= 5 and learned
    assert sorted(p.score for p in learned) == [p.score for p in reversed(learned)]  # best first
    offered = changed = 0
    for p in rules:
        f = proposal_features(index, p.box, p.label, p.score, p.source)
        expected = scorer.blend * p.score + (1 - scorer.blend) * float(scorer.probability(f[None])[0])
        q = next((q for q in learned if bev_iou(q.box, p.box) > 0.999 and q.label == p.label), None)
        if expected < scorer.floor:
            assert q is None
            continue
        offered += 1
        assert q.score == pytest.approx(expected, abs=1e-9)
        assert q.rule_score == p.score and p.rule_score is None  # the rules' own, kept
        changed += abs(q.score - p.score) > 0.01
    assert offered == len(learned) and changed  # nothing else offered; the model has a say


def test_shape_proposals_under_the_floor_are_not_offered_and_the_floor_is_the_file_s():
    """Rescoring leaves out the shape proposals it scores under the floor (not the camera's); a file
    without a floor (an older one) offers every proposal, one with a floor out of [0, 1] is refused."""
    index = prepare_frame(make_scene(3).points).index
    rules = propose(index, config=RULES)
    shape = [p for p in rules if p.source == "shape"]
    camera = replace(shape[-1], source="masks", score=0.05)
    open_door = LearnedScorer.from_json({k: v for k, v in load_scorer().to_json().items() if k != "floor"})
    assert open_door.floor == 0.0
    everything = open_door.rescore(index, [camera, *shape])
    assert len(everything) == len(shape) + 1
    middle = sorted(p.score for p in everything if p.source == "shape")[len(shape) // 2]
    strict = replace(open_door, floor=middle)
    kept = strict.rescore(index, [camera, *shape])
    assert camera in kept  # the camera's proposals keep their own scores, floor or none
    assert sorted(p.score for p in kept if p.source == "shape") == sorted(
        p.score for p in everything if p.source == "shape" and p.score >= middle)
    with pytest.raises(ValueError, match="floor"):
        LearnedScorer.from_json(_doc(floor=1.5))


def test_proposals_from_the_camera_keep_their_own_scores():
    """The training frames had no masks: a camera proposal's score is the rules' (the mask's) as it was."""
    index = prepare_frame(make_scene(3).points).index
    shape = propose(index, config=RULES)[0]
    camera = replace(shape, source="masks", score=0.42)
    out = load_scorer().rescore(index, [camera, shape])
    assert next(p for p in out if p.source == "masks").score == 0.42
    assert next(p for p in out if p.source == "masks").rule_score is None
    assert next(p for p in out if p.source == "shape").score != shape.score


def _doc(**change) -> dict:
    doc = load_scorer().to_json()
    doc.update(change)
    return doc


@pytest.mark.parametrize("change, why", [
    ({"features": list(NAMES[:-1])}, "other features"),
    ({"format": "something else"}, "format"),
    ({"coef": [float("nan")] * len(NAMES)}, "finite"),
    ({"scale": [0.0] * len(NAMES)}, "scale > 0"),
    ({"blend": 1.5}, "blend"),
])
def test_a_scorer_fitted_on_other_features_or_broken_is_refused(change, why):
    with pytest.raises(ValueError, match=why):
        LearnedScorer.from_json(_doc(**change))


def test_without_a_usable_scorer_the_rules_score_and_the_log_says_why(tmp_path, caplog, monkeypatch):
    stale = tmp_path / "scorer.json"
    stale.write_text(json.dumps(_doc(features=["rule_score"])))
    missing = tmp_path / "none.json"
    with caplog.at_level(logging.WARNING, logger="latte.proposals.learned"):
        assert load_scorer(stale) is None and load_scorer(missing) is None
    assert "other features" in caplog.text and "no proposal scorer" in caplog.text
    module = sys.modules["latte.proposals.propose"]  # the package's name "propose" is the function
    monkeypatch.setattr(module, "load_scorer", lambda: load_scorer(stale))
    index = prepare_frame(make_scene(3).points).index
    assert [(p.label, p.score) for p in propose(index)] == [(p.label, p.score) for p in propose(index, config=RULES)]


def test_a_round_trip_through_json_keeps_the_scorer():
    scorer = load_scorer()
    again = LearnedScorer.from_json(json.loads(json.dumps(scorer.to_json())))
    x = np.random.default_rng(0).normal(size=(7, len(NAMES)))
    assert np.array_equal(again.probability(x), scorer.probability(x))


def test_train_scorer_rebuilds_a_loadable_model_from_the_tuning_part(kitti_data, tmp_path):
    """``make scorer``'s command, writing elsewhere: a model of the tuning part's examples, both verdicts."""
    out = tmp_path / "scorer.json"
    run = subprocess.run([sys.executable, "train_scorer.py", "--out", str(out)], cwd=REPO / "bench",
                         capture_output=True, text=True, env={"LATTE_KITTI_DATA": str(kitti_data), "PATH": "/usr/bin",
                                                             "OMP_NUM_THREADS": "1"})
    assert run.returncode == 0, run.stderr
    rebuilt = LearnedScorer.from_json(json.loads(out.read_text()))
    assert rebuilt.about["examples"] == load_scorer(MODEL).about["examples"]  # the shipped one is of today's rules
    assert rebuilt.floor == load_scorer(MODEL).floor
    assert "wrote" in run.stdout


def test_the_propose_route_says_the_rules_own_score_beside_the_learned_one(app):
    """A shape proposal's ``attributes.rules`` is the rules' score its ``score`` was blended from; a camera
    proposal's score is its own (no ``rules``)."""
    from synthetic_data import SYN_SEQ

    client = app.test_client()
    boxes = client.post(f"/api/frames/{SYN_SEQ}/0000000000/propose", json={}).get_json()["boxes"]
    kinds = {b["attributes"]["proposal"] for b in boxes}
    assert kinds == {"masks", "shape"}, kinds  # the camera's instances, and shapes outside its view
    for b in boxes:
        a = b["attributes"]
        assert ("rules" in a) == (a["proposal"] == "shape"), a
        if "rules" in a:
            assert 0.0 <= a["rules"] <= 1.0
