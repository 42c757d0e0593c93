"""What the app holds for its lifetime, reached from views through :func:`get_state`."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from flask import current_app

from app.frames import FrameCache
from app.jobs import Jobs
from app.worlds import WorldCache
from latte.dataset import Dataset, FrameRef
from latte.learning import PriorLearner
from latte.learning.proposals import ProposalLearner
from latte.oneclick import FrameIndex
from latte.review import ReviewIndex
from latte.segmentation.sources import ModelSlot
from latte.settings import Settings
from latte.store import AnnotationStore
from latte.tracking.poses import PoseJobs
from latte.world_labels import WorldLabelStore


@dataclass
class LatteState:
    dataset: Dataset
    store: AnnotationStore
    frames: FrameCache
    segmenter: ModelSlot  # Mask R-CNN, loaded on first use
    classifier: ModelSlot  # the Inception v3 crop classifier, loaded on first use
    cache_dir: Path  # model results per frame, odometry poses per sequence
    poses: PoseJobs  # odometry computed in the background
    review: ReviewIndex  # what is left to check, per sequence
    jobs: Jobs  # long work (tracking through frames) off the request threads
    settings: dict[str, Settings]  # each recording's: the settings file's, then its own latte.toml's
    learner: PriorLearner  # the size priors learned from the boxes checked in this project
    proposal_learner: ProposalLearner  # which proposals this project's annotator keeps and deletes
    world_labels: WorldLabelStore | None = None  # the labels painted on the drives' static worlds
    worlds: WorldCache | None = None  # the stretches of those worlds the page paints
    defaults: Settings = field(default_factory=Settings)  # the settings file's (no recording's own)
    _applied: dict = field(default_factory=dict, repr=False)  # sequence -> (version, base, settings)

    def settings_of(self, sequence: str) -> Settings:
        """The recording's settings with the project's learned size priors in force: one object while
        neither changes (the frames' proposals are kept per settings object)."""
        base = self.settings[sequence]
        version = self.learner.refresh()
        known = self._applied.get(sequence)
        if known is None or known[0] != version or known[1] is not base:
            known = (version, base, base.with_priors(self.learner.priors(base.oneclick.size_priors)))
            self._applied[sequence] = known
        return known[2]

    def index_of(self, ref: FrameRef) -> FrameIndex:
        """The frame's one-click index (from the frame cache), fitting with the priors in force."""
        return self.frames.get(ref).frame.index.use_priors(self.settings_of(ref.sequence_id).oneclick.size_priors)


def get_state() -> LatteState:
    return current_app.extensions["latte"]
