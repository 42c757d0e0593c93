"""Proposals rescored by what the annotator of this project kept and deleted.

Every proposal the tool offers is remembered with its features (:mod:`latte.proposals.features`)
under ``<annotations>/learned/proposed/<sequence>/<frame>.json``.  Once the frame is saved, the
annotator's verdict on each is read from it: a proposal saved verified, or kept with its class and
moved or resized by under :data:`KEPT_SHIFT` m (saved as proposed, too), is a positive; one the
annotator deleted is a negative (the store remembers deletions, unsaved ones too); one moved
farther, or given another class, says nothing of the proposal's own worth.  The verdicts are
derived from the saved frames whenever they change, never kept apart from them.

A logistic regression over the standardised features (scikit-learn) is retrained in the
background after the verdicts change (never inside a request), once there are
:data:`MIN_EXAMPLES` of each verdict.  How much its probability ``p`` counts is measured, not
set: cross-validated on the project's own verdicts, the share of the rules' mistakes (their
score read at the sure score) the model mends is its weight ``w``, and a proposal's score is
``w p + (1 - w) rule``.  A model no better than the rules has no say; a fresh project scores as
the rules do.
"""

from __future__ import annotations

import json
import threading
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np

from latte.annotation import BoxAnnotation
from latte.atomic import atomic_write
from latte.jsonfile import read_json
from latte.proposals.config import SURE_SCORE
from latte.proposals.features import NAMES
from latte.proposals.logistic import fit, predict
from latte.store import AnnotationStore, FrameAnnotation

KEPT_SHIFT = 0.3  # m: a kept proposal moved or resized less than this was right as proposed
MIN_EXAMPLES = 5  # of each verdict before a model is fitted and cross-validated
MAX_REMEMBERED = 400  # proposals remembered per frame (the newest)
PROPOSED = Path("learned") / "proposed"
RECORD = {"id", "label", "center", "size", "features"}  # what is remembered of each proposal


def verdicts(proposed: list[dict], annotation: FrameAnnotation) -> list[tuple[list[float], int]]:
    """``[(features, 1 kept | 0 deleted)]`` of the remembered ``proposed`` boxes the saved frame decides."""
    saved = {b.id: b for b in annotation.boxes}
    deleted = {b.id for b in annotation.deleted}
    out = []
    for p in proposed:
        box = saved.get(p["id"])
        if box is not None and p.get("saved") and not box.verified:
            continue  # saved by the tool itself (latte prelabel --boxes): only verifying it is a verdict
        if box is not None:
            shift = max(float(np.max(np.abs(np.subtract(box.box.center, p["center"])))),
                        float(np.max(np.abs(np.subtract(box.box.size, p["size"])))))
            if box.label == p["label"] and (box.verified or shift < KEPT_SHIFT):
                out.append((p["features"], 1))
        elif p["id"] in deleted:
            out.append((p["features"], 0))
    return out


class ProposalLearner:
    """A project's memory of its proposals, the annotator's verdicts on them, and the model they train.

    ``sequences``: the recordings whose frames count.  Safe across request threads; ``background``
    False retrains inside :meth:`refresh` (benches, tests).
    """

    def __init__(self, store: AnnotationStore, sequences: Callable[[], Iterable[str]], background: bool = True):
        self.store = store
        self.sequences = sequences
        self.background = background
        self.root = store.root / PROPOSED
        self._lock = threading.Lock()
        self._memory: dict[tuple[str, str], list[dict]] = {}  # read from the files once
        self._decided: dict[tuple[str, str], tuple[int, list]] = {}  # (sequence, frame) -> (revision, verdicts)
        self._seen_saves = -1
        self._training = False
        self._stale = False
        # (model: (scaler mean, scale, coefficients, intercept) or None, (positives, negatives), weight,
        # the model's cross-validated accuracy or None, the rules' accuracy), swapped whole when retrained:
        # a reader sees one training or the next
        self._trained: tuple = (None, (0, 0), 0.0, None, 1.0)
        self.version = 0

    @property
    def model(self):
        return self._trained[0]

    @property
    def counts(self) -> tuple[int, int]:
        """(kept, deleted): the verdicts the model in use was trained on."""
        return self._trained[1]

    @property
    def weight(self) -> float:
        """How much the learned score counts (0-1): the share of the rules' mistakes it mends."""
        return self._trained[2]

    @property
    def accuracies(self) -> tuple[float | None, float]:
        """(the model's accuracy cross-validated on the verdicts, None with too few; the rules' accuracy)."""
        return self._trained[3], self._trained[4]

    # -- memory of what was proposed

    def _path(self, sequence: str, frame: str) -> Path:
        return self.root / sequence / f"{frame}.json"

    def _remembered(self, sequence: str, frame: str) -> list[dict]:
        key = (sequence, frame)
        if key not in self._memory:
            path = self._path(sequence, frame)
            try:
                found = read_json(path, ValueError).get("proposals", []) if path.is_file() else []
                self._memory[key] = [p for p in found if isinstance(p, dict) and RECORD <= p.keys()
                                     and len(p["features"]) == len(NAMES)]
            except (ValueError, AttributeError, TypeError):  # damaged: what it held is forgotten
                self._memory[key] = []
        return self._memory[key]

    def remember(self, sequence: str, frame: str, offered: list[tuple[BoxAnnotation, np.ndarray]],
                 saved: bool = False) -> None:
        """Remember the boxes just offered for a frame, with their features (the newest kept first).
        ``saved``: the tool saved them itself (``latte prelabel --boxes``): a box of theirs the annotator
        left as it is says nothing, only verifying or deleting it does."""
        if not offered:
            return
        with self._lock:
            fresh = [{"id": b.id, "label": b.label, "center": list(b.box.center), "size": list(b.box.size),
                      "features": [round(float(v), 5) for v in f], **({"saved": True} if saved else {})}
                     for b, f in offered]
            ids = {p["id"] for p in fresh}
            kept = (fresh + [p for p in self._remembered(sequence, frame) if p["id"] not in ids])[:MAX_REMEMBERED]
            self._memory[(sequence, frame)] = kept
            path = self._path(sequence, frame)
            path.parent.mkdir(parents=True, exist_ok=True)
            atomic_write(path, json.dumps({"proposals": kept}).encode())
            self._decided.pop((sequence, frame), None)  # decided again with these at the next look
            self._seen_saves = -1

    def _frames_remembered(self) -> list[tuple[str, str]]:
        out = []
        for sequence in self.sequences():
            folder = self.root / sequence
            if folder.is_dir():
                out += [(sequence, p.stem) for p in folder.glob("*.json")]
        return out

    # -- the verdicts and the model

    def examples(self) -> tuple[np.ndarray, np.ndarray]:
        """All verdicts so far: features (M, F) and 1 kept / 0 deleted (M,)."""
        found = [v for _, decided in self._decided.values() for v in decided]
        if not found:
            return np.zeros((0, len(NAMES))), np.zeros(0, dtype=np.int64)
        return np.array([f for f, _ in found], dtype=np.float64), np.array([y for _, y in found], dtype=np.int64)

    def refresh(self) -> int:
        """Read the verdicts of the frames saved since the last look; retrain (in the background) if they
        changed.  Returns the version of the model in use."""
        saves = self.store.saves
        if saves == self._seen_saves:
            return self.version
        with self._lock:
            changed = False
            revisions = {}
            for sequence, frame in self._frames_remembered():
                if sequence not in revisions:
                    revisions[sequence] = self.store.revisions(sequence)
                revision = revisions[sequence].get(frame, 0)
                known = self._decided.get((sequence, frame))
                if known is not None and known[0] == revision:
                    continue
                decided = verdicts(self._remembered(sequence, frame), self.store.load(sequence, frame)) \
                    if revision else []
                self._decided[(sequence, frame)] = (revision, decided)
                changed = True
            self._seen_saves = saves
            if not changed:
                return self.version
            if not self.background:
                self._train(*self.examples())
                return self.version
            self._stale = True
            if not self._training:
                self._training = True
                threading.Thread(target=self._train_while_stale, name="learn-proposals", daemon=True).start()
            return self.version

    def _train_while_stale(self) -> None:
        while True:
            with self._lock:
                if not self._stale:
                    self._training = False
                    return
                self._stale = False
                x, y = self.examples()
            self._train(x, y)

    def _train(self, x: np.ndarray, y: np.ndarray) -> None:
        counts = (int(np.sum(y == 1)), int(np.sum(y == 0)))
        if min(counts) >= MIN_EXAMPLES:
            accuracy, rules = cross_validated(x, y), rules_accuracy(x, y)
            self._trained = (fit(x, y), counts, mended(accuracy, rules), accuracy, rules)
        else:
            self._trained = (None, counts, 0.0, None, rules_accuracy(x, y))
        self.version += 1

    def rescore(self, features: np.ndarray, rule: np.ndarray) -> tuple[np.ndarray, float]:
        """The (K,) scores of proposals with these (K, F) features and (K,) rules' scores, and the weight
        (0-1) what was learned has in them (0: the rules' scores as they are)."""
        model, _, weight, _, _ = self._trained
        rule = np.asarray(rule, dtype=np.float64)
        if model is None or weight == 0.0 or not len(rule):
            return rule, 0.0
        return weight * predict(model, features) + (1.0 - weight) * rule, weight


def cross_validated(x: np.ndarray, y: np.ndarray, folds: int = 5) -> float | None:
    """The model's accuracy by ``folds``-fold cross-validation on the project's own verdicts (None with too
    few of either)."""
    from sklearn.model_selection import StratifiedKFold

    if min(int(np.sum(y == 1)), int(np.sum(y == 0))) < folds:
        return None
    right = 0
    for train, test in StratifiedKFold(folds, shuffle=True, random_state=0).split(x, y):
        right += int(np.sum((predict(fit(x[train], y[train]), x[test]) >= 0.5) == y[test]))
    return right / len(y)


def rules_accuracy(x: np.ndarray, y: np.ndarray) -> float:
    """How often the rules' score (feature 0), read at the sure score, agrees with the verdicts ``y``."""
    return float(np.mean((x[:, 0] >= SURE_SCORE) == y)) if len(y) else 1.0


def mended(model: float | None, rules: float) -> float:
    """The share (0-1) of the rules' mistakes that a model of cross-validated accuracy ``model`` mends, the
    rules being right ``rules`` of the time: 0 where the model does no better, or the rules make no mistake."""
    if model is None or rules >= 1.0:
        return 0.0
    return float(np.clip((model - rules) / (1.0 - rules), 0.0, 1.0))


def trust(x: np.ndarray, y: np.ndarray) -> float:
    """The weight a model of the verdicts ``y`` earns: the share of the rules' mistakes on them it mends,
    cross-validated (the model's probability read at 0.5, the rules' score at the sure score)."""
    return mended(cross_validated(x, y), rules_accuracy(x, y))
