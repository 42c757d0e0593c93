"""Proposals rescored by what the annotator of the project kept and deleted."""

from __future__ import annotations

import time

import numpy as np
import pytest
from synthetic_data import SYN_SEQ

from latte.annotation import BoxAnnotation
from latte.geometry import Box3D
from latte.learning.proposals import MIN_EXAMPLES, ProposalLearner, cross_validated, fit, predict, trust, verdicts
from latte.proposals.features import NAMES
from latte.store import AnnotationStore, FrameAnnotation

CROWD = NAMES.index("crowd")


def _box(i: int, label="Car", verified=False, dx=0.0) -> BoxAnnotation:
    return BoxAnnotation(f"p{i}", Box3D((10.0 + 5 * i + dx, 2.0, -0.9), (4.0, 1.7, 1.5), 0.0), label,
                         source="auto", verified=verified)


def _features(i: int, crowded: bool) -> np.ndarray:
    f = np.zeros(len(NAMES))
    f[0] = 0.6  # the rules' score: the same for all
    f[CROWD] = 4.0 + 0.01 * i if crowded else 0.01 * i  # a facade's piece is crowded by the rest of it
    return f


def _remembered(box: BoxAnnotation, features: np.ndarray) -> dict:
    return {"id": box.id, "label": box.label, "center": list(box.box.center), "size": list(box.box.size),
            "features": list(features)}


def test_the_saved_frame_says_which_proposals_were_kept_and_which_deleted():
    proposed = [_remembered(_box(i), _features(i, False)) for i in range(6)]
    saved = FrameAnnotation("s", "f", 1, (
        _box(0, verified=True, dx=0.8),  # verified: kept, however much it was moved
        _box(1, dx=0.1),  # kept, nudged: right as proposed
        _box(2, dx=0.6),  # kept unverified but moved far: says nothing yet
        _box(3),  # saved untouched and unverified: not looked at yet
        _box(4, "Van", verified=True),  # its class was wrong
    ), deleted=(_box(5),))
    assert [(f[CROWD], y) for f, y in verdicts(proposed, saved)] == [(0.0, 1), (0.01, 1), (0.03, 1), (0.05, 0)]


def test_a_model_learned_from_the_verdicts_has_the_say_its_record_earns(tmp_path):
    store = AnnotationStore(tmp_path)
    learner = ProposalLearner(store, lambda: ["s"], background=False)
    rule = np.full(4, 0.6)
    probe = np.array([_features(50, False), _features(51, False), _features(50, True), _features(51, True)])
    assert learner.rescore(probe, rule) == (pytest.approx(rule), 0.0)  # a fresh project: the rules' scores
    for frame in range(4):
        boxes = [_box(i) for i in range(4)]
        learner.remember("s", f"{frame:03d}", [(b, _features(10 * frame + i, crowded=i >= 2))
                                               for i, b in enumerate(boxes)])
        # the annotator keeps the two free-standing ones and deletes the two crowded ones
        store.save("s", f"{frame:03d}", 0, [_box(0, verified=True), _box(1, verified=True)], deleted=boxes[2:])
        learner.refresh()
        assert learner.counts == (2 * (frame + 1), 2 * (frame + 1))
        scores, weight = learner.rescore(probe, rule)
        if 2 * (frame + 1) < MIN_EXAMPLES:
            assert weight == 0.0 and learner.model is None  # too few to fit and cross-validate
    # The rules said "sure" of all (0.6): half wrong.  The model is right about every one of them, cross-
    # validated: it mends all of the rules' mistakes, and has the whole say.
    assert weight == 1.0 and (scores[:2] > 0.7).all() and (scores[2:] < 0.3).all()
    again = ProposalLearner(store, lambda: ["s"], background=False)  # a restart: the memory is on disk
    again.refresh()
    assert again.counts == learner.counts


def test_retraining_runs_in_the_background_after_a_save(tmp_path):
    store = AnnotationStore(tmp_path)
    learner = ProposalLearner(store, lambda: ["s"])
    boxes = [_box(i) for i in range(2 * MIN_EXAMPLES)]
    learner.remember("s", "f", [(b, _features(i, crowded=i % 2 == 1)) for i, b in enumerate(boxes)])
    store.save("s", "f", 0, boxes[::2], deleted=boxes[1::2])
    version = learner.refresh()
    deadline = time.monotonic() + 30
    while learner.version == version and time.monotonic() < deadline:
        time.sleep(0.05)
    assert learner.counts == (MIN_EXAMPLES, MIN_EXAMPLES) and learner.model is not None


def test_a_damaged_memory_file_is_forgotten_not_fatal(tmp_path):
    store = AnnotationStore(tmp_path)
    path = tmp_path / "learned" / "proposed" / "s" / "f.json"
    path.parent.mkdir(parents=True)
    path.write_text("[1, 2")
    store.save("s", "f", 0, [_box(0, verified=True)])
    learner = ProposalLearner(store, lambda: ["s"], background=False)
    learner.refresh()
    assert learner.counts == (0, 0) and learner.model is None


def test_cross_validation_on_the_project_s_own_verdicts_and_the_trust_it_earns():
    x = np.array([_features(i, crowded=i % 2 == 1) for i in range(40)])
    y = np.array([0 if i % 2 else 1 for i in range(40)])
    assert cross_validated(x, y) == 1.0
    assert cross_validated(x[:6], y[:6]) is None  # too few of each verdict to fold
    assert predict(fit(x, y), x[:2]).shape == (2,)
    assert trust(x, y) == 1.0  # the rules (0.6 for all) are wrong on every deleted one; the model on none
    right = x.copy()
    right[:, 0] = np.where(y == 1, 0.8, 0.2)  # rules that were right all along leave the model no say
    assert trust(right, y) == 0.0


FRAME = "0000000000"


def test_the_app_remembers_its_proposals_and_learns_from_the_save(client, app):
    base = f"/api/frames/{SYN_SEQ}/{FRAME}"
    offered = client.post(f"{base}/propose").get_json()["boxes"]
    assert offered and all("learned" not in b["attributes"] for b in offered)
    learner = app.extensions["latte"].proposal_learner
    remembered = learner._remembered(SYN_SEQ, FRAME)
    assert {p["id"] for p in remembered} == {b["id"] for b in offered}
    kept, deleted = offered[:1], offered[1:]
    for b in kept:
        b["verified"] = True
    r = client.put(f"{base}/annotation", json={"revision": 0, "boxes": kept, "deleted": deleted})
    assert r.status_code == 200
    learner.refresh()
    deadline = time.monotonic() + 30
    while learner.counts == (0, 0) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert learner.counts == (len(kept), len(deleted))


def test_latte_learn_says_what_the_proposals_learned(tmp_path, capsys):
    from latte.cli import main

    store = AnnotationStore(tmp_path)
    learner = ProposalLearner(store, lambda: ["drive"], background=False)
    for frame in range(5):
        boxes = [_box(i) for i in range(4)]
        learner.remember("drive", f"{frame:03d}", [(b, _features(10 * frame + i, crowded=i >= 2))
                                                   for i, b in enumerate(boxes)])
        store.save("drive", f"{frame:03d}", 0, [_box(0, verified=True), _box(1)], deleted=boxes[2:])
    assert main(["learn", "--annotations", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "proposals: 10 kept and 10 deleted by the annotator" in out
    assert "100.0% right by 5-fold cross-validation, the rules' score 50.0%: it has weight 1.00" in out


def test_boxes_the_tool_saved_itself_teach_only_once_the_annotator_looked():
    proposed = [dict(_remembered(_box(i), _features(i, False)), saved=True) for i in range(4)]
    saved = FrameAnnotation("s", "f", 2, (_box(0), _box(1, verified=True), _box(2, dx=0.1)), deleted=(_box(3),))
    assert [(f[CROWD], y) for f, y in verdicts(proposed, saved)] == [(0.01, 1), (0.03, 0)]


def test_the_objects_tracking_proposes_and_prelabel_saves_are_remembered(client, app, synthetic_root, tmp_path):
    from latte.dataset import Dataset
    from latte.prelabel import propose_sequence

    base = f"/api/frames/{SYN_SEQ}/{FRAME}"
    assert client.put(f"{base}/annotation", json={"revision": 0, "boxes": []}).status_code == 200
    r = client.post(f"{base}/propagate", json={"to_frame": "0000000001", "propose_new": True}).get_json()
    new = [b["id"] for b in r["boxes"] if b["attributes"].get("new")]
    assert new  # nothing was carried: every object entered
    learner = app.extensions["latte"].proposal_learner
    assert {p["id"] for p in learner._remembered(SYN_SEQ, "0000000001")} == set(new)

    store = AnnotationStore(tmp_path / "prelabelled")
    result = propose_sequence(Dataset.discover(synthetic_root), store, SYN_SEQ, progress=False)
    assert result.boxes > 0
    memory = ProposalLearner(store, lambda: [SYN_SEQ], background=False)
    remembered = [p for f in result.written for p in memory._remembered(SYN_SEQ, f)]
    assert len(remembered) == result.boxes and all(p["saved"] for p in remembered)
    memory.refresh()
    assert memory.counts == (0, 0)  # saved by the tool, untouched: no verdict yet
