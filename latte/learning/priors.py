"""Size priors learned from the boxes an annotator checked in this project.

The default priors are KITTI's medians (a car 3.9 x 1.6 m); where a project's objects are
sized otherwise (the raw drive's sedans are 4.6-4.7 m long, Argoverse's pedestrians are
labelled 0.6 x 0.65 m) every box completed from the prior costs a fix.  Each checked box
(verified, drawn by hand or imported: :func:`latte.provenance.checked`) is a measurement of its
class in this project.  An object boxed in many frames is one object, not many: a track's boxes
give one size (their median), a box without a track its own.  Once a class has
:data:`MIN_OBJECTS` such objects, its prior is their median length, width and height, with
their spread (1.4826 times the median absolute deviation: the standard deviation of normal
data).  Nothing learned moves a box: priors shape the boxes the tool makes next.

:class:`PriorLearner` keeps the objects of every saved frame and re-reads only the frames saved
since it last looked (the store counts its saves): what is learned is always what the saved boxes
say, never a copy that could fall behind them.  The classes an annotator set back to their
default are kept in ``<annotations>/learned/priors.json``.
"""

from __future__ import annotations

import json
import threading
from collections import defaultdict
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from latte.annotation import BoxAnnotation
from latte.atomic import atomic_write
from latte.jsonfile import read_json
from latte.labels.classes import CLASSES
from latte.provenance import checked
from latte.store import AnnotationStore

MIN_OBJECTS = 5  # checked objects of a class before its prior is learned from them
PRIORS_FILE = Path("learned") / "priors.json"


@dataclass(frozen=True)
class LearnedPrior:
    """A class's size (length, width, height; m) as the project's checked objects have it."""

    size: tuple[float, float, float]
    spread: tuple[float, float, float]
    objects: int  # objects measured (a track counts once)
    boxes: int  # checked boxes they come from

    def to_json(self) -> dict:
        return {"size": list(self.size), "spread": list(self.spread), "objects": self.objects, "boxes": self.boxes}


Measurement = tuple[str, str, "int | None", tuple[float, float, float]]  # (sequence, label, track id, size)


def measurements(sequence: str, boxes: Iterable[BoxAnnotation]) -> list[Measurement]:
    """What a frame's ``boxes`` say of their classes' sizes: the checked ones, as measurements."""
    return [(sequence, b.label, b.track_id, tuple(float(v) for v in b.box.size))
            for b in boxes if checked(b) and b.label in CLASSES]


def object_sizes(found: Iterable[Measurement]) -> dict[str, list[tuple[np.ndarray, int]]]:
    """``{label: [(size (3,), boxes)]}``: one size per object measured: a track's median over its
    boxes (of its most common label), an untracked box's own."""
    tracks: dict[tuple[str, int], list[tuple[str, tuple]]] = defaultdict(list)
    out: dict[str, list[tuple[np.ndarray, int]]] = defaultdict(list)
    for sequence, label, track_id, size in found:
        if track_id is None:
            out[label].append((np.asarray(size, dtype=np.float64), 1))
        else:
            tracks[(sequence, track_id)].append((label, size))
    for boxes in tracks.values():
        labels = [label for label, _ in boxes]
        label = max(sorted(set(labels)), key=labels.count)
        sizes = np.array([size for lab, size in boxes if lab == label], dtype=np.float64)
        out[label].append((np.median(sizes, axis=0), len(sizes)))
    return dict(out)


def learn_priors(found: Iterable[Measurement], min_objects: int = MIN_OBJECTS) -> dict[str, LearnedPrior]:
    """The :class:`LearnedPrior` of each class with ``min_objects`` objects :func:`measured <measurements>`;
    sizes rounded to the centimetre."""
    out = {}
    for label, measured in object_sizes(found).items():
        if len(measured) < min_objects:
            continue
        sizes = np.array([s for s, _ in measured])
        median = np.median(sizes, axis=0)
        spread = 1.4826 * np.median(np.abs(sizes - median), axis=0)
        out[label] = LearnedPrior(tuple(round(float(v), 2) for v in median),
                                  tuple(round(float(v), 2) for v in spread),
                                  len(measured), sum(n for _, n in measured))
    return out


class PriorLearner:
    """A project's learned priors, kept up to date with its store.

    ``sequences``: the recordings whose saved frames count (the dataset's).  :meth:`refresh` reads
    what was saved since the last look; :meth:`priors` gives the priors in force over defaults.
    Safe across request threads.
    """

    def __init__(self, store: AnnotationStore, sequences: Callable[[], Iterable[str]], min_objects: int = MIN_OBJECTS):
        self.store = store
        self.sequences = sequences
        self.min_objects = min_objects
        self.path = store.root / PRIORS_FILE
        self._lock = threading.Lock()
        self._frames: dict[tuple[str, str], tuple[int, list[Measurement]]] = {}  # (sequence, frame) -> revision
        self._seen_saves = -1
        self.version = 0  # moves whenever the priors in force may have changed
        self.learned: dict[str, LearnedPrior] = {}  # from the frames read so far
        self.reset: set[str] = set()  # classes the annotator set back to their default
        self._load()

    def _load(self) -> None:
        if not self.path.is_file():
            return
        try:
            self.reset = {k for k in read_json(self.path, ValueError).get("reset", []) if k in CLASSES}
        except (ValueError, AttributeError, TypeError):  # a damaged file: no class is set back
            self.reset = set()

    def _save(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(self.path, json.dumps({"reset": sorted(self.reset)}, indent=1).encode())

    def refresh(self) -> int:
        """Read the frames saved since the last look and learn again if any was; the version."""
        saves = self.store.saves
        if saves == self._seen_saves:
            return self.version
        with self._lock:
            if saves == self._seen_saves:
                return self.version
            changed = False
            for sequence in self.sequences():
                for frame, revision in self.store.revisions(sequence).items():
                    known = self._frames.get((sequence, frame))
                    if known is not None and known[0] == revision:
                        continue
                    self._frames[(sequence, frame)] = (revision, measurements(sequence,
                                                                              self.store.load(sequence, frame).boxes))
                    changed = True
            self._seen_saves = saves
            if changed:
                learned = learn_priors(self._measured(), self.min_objects)
                if learned != self.learned:
                    self.learned = learned
                    self.version += 1
            return self.version

    def _measured(self) -> list[Measurement]:
        return [m for _, found in self._frames.values() for m in found]

    def priors(self, defaults: dict[str, tuple[float, float, float]]) -> dict[str, tuple[float, float, float]]:
        """The size prior in force for each class: learned where it is (and not set back), else ``defaults``'."""
        out = dict(defaults)
        for label, prior in self.learned.items():
            if label not in self.reset:
                out[label] = prior.size
        return out

    def table(self, defaults: dict[str, tuple[float, float, float]]) -> dict[str, dict]:
        """``{class: {size, source, default, learned, reset}}`` for the page: the size in force, where it comes
        from (``"learned"`` or ``"default"``), the default's size, what was learned (None: not yet, with
        ``objects`` counted so far) and whether the annotator set the class back to its default."""
        counts = {}
        with self._lock:
            for label, measured in object_sizes(self._measured()).items():
                counts[label] = len(measured)
        out = {}
        for label in CLASSES:
            learned = self.learned.get(label)
            use = learned is not None and label not in self.reset
            out[label] = {"size": list(learned.size) if use else (list(defaults[label]) if label in defaults else None),
                          "source": "learned" if use else "default",
                          "default": list(defaults[label]) if label in defaults else None,
                          "learned": learned.to_json() if learned else None,
                          "objects": counts.get(label, 0), "min_objects": self.min_objects,
                          "reset": label in self.reset}
        return out

    def set_reset(self, label: str, reset: bool) -> None:
        """Set ``label`` back to its default prior (``reset``) or to what is learned; kept in the file."""
        if label not in CLASSES:
            raise KeyError(label)
        with self._lock:
            if (label in self.reset) == reset:
                return
            (self.reset.add if reset else self.reset.discard)(label)
            self.version += 1
            self._save()
