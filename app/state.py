"""What the app holds for its lifetime, reached from views through :func:`get_state`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from flask import current_app

from app.frames import FrameCache
from app.jobs import Jobs
from latte.dataset import Dataset
from latte.review import ReviewIndex
from latte.segmentation.sources import ModelSlot
from latte.settings import Settings
from latte.store import AnnotationStore
from latte.tracking.poses import PoseJobs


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

    def settings_of(self, sequence: str) -> Settings:
        return self.settings[sequence]


def get_state() -> LatteState:
    return current_app.extensions["latte"]
