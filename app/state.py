"""What the app holds for its lifetime, reached from views through :func:`get_state`."""

from __future__ import annotations

from dataclasses import dataclass

from flask import current_app

from app.frames import FrameCache
from latte.dataset import Dataset
from latte.store import AnnotationStore


@dataclass
class LatteState:
    dataset: Dataset
    store: AnnotationStore
    frames: FrameCache


def get_state() -> LatteState:
    return current_app.extensions["latte"]
