"""The Flask app: ``create_app(config)`` wires the dataset, the store and one blueprint per resource."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from flask import Flask

from latte.dataset import Dataset
from latte.store import AnnotationStore


def create_app(config: dict[str, Any] | None = None) -> Flask:
    """Create the app.

    Settings: ``DATA_DIR`` (required: a sequence or a folder of them),
    ``ANNOTATIONS_DIR`` (default ``./annotations``), ``FRAME_CACHE_SIZE`` (frames
    kept loaded, default 8), ``MAX_CONTENT_LENGTH`` (request body limit, 2 MiB),
    ``NODE_MODULES`` (where ``npm ci`` put three.js; default: beside ``app/``).
    """
    app = Flask(__name__)
    app.config.from_mapping(
        ANNOTATIONS_DIR="annotations",
        FRAME_CACHE_SIZE=8,
        MAX_CONTENT_LENGTH=2 * 1024 * 1024,
        NODE_MODULES=str(Path(__file__).resolve().parents[1] / "node_modules"),
    )
    if config:
        app.config.from_mapping(config)
    if not app.config.get("DATA_DIR"):
        raise ValueError("DATA_DIR is required: the folder holding the recordings")

    from app import errors, frames, state
    from app.api import annotations, frame_data, fusion, page, sequences

    app.extensions["latte"] = state.LatteState(
        dataset=Dataset.discover(Path(app.config["DATA_DIR"])),
        store=AnnotationStore(Path(app.config["ANNOTATIONS_DIR"])),
        frames=frames.FrameCache(int(app.config["FRAME_CACHE_SIZE"])),
    )
    app.json.sort_keys = False
    errors.init_app(app)
    app.register_blueprint(sequences.bp)
    app.register_blueprint(frame_data.bp)
    app.register_blueprint(annotations.bp)
    app.register_blueprint(fusion.bp)
    app.register_blueprint(page.bp)
    return app
