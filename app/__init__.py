"""The Flask app: ``create_app(config)`` wires the dataset, the store and one blueprint per resource."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from flask import Flask

from latte.dataset import Dataset
from latte.learning import PriorLearner
from latte.learning.proposals import ProposalLearner
from latte.review import ReviewIndex
from latte.segmentation.base import DEFAULT_MIN_SCORE
from latte.segmentation.sources import ModelSlot
from latte.segmentation.weights import CLASSIFIER_WEIGHTS, MASKRCNN_WEIGHTS, resolve_weights
from latte.settings import load_settings
from latte.store import AnnotationStore
from latte.tracking.poses import PoseJobs
from latte.world_labels import WorldLabelStore


# torch and torchvision are imported when a model is first loaded, not when the app starts; the weights
# file is found first (that needs no torch), so a server without weights says so at once.
def _load_maskrcnn(cfg):
    path = resolve_weights(MASKRCNN_WEIGHTS, cfg["MASKRCNN_WEIGHTS"])
    from latte.segmentation.maskrcnn import load_maskrcnn

    return load_maskrcnn(path, float(cfg["MIN_SCORE"]), cfg["DEVICE"])


def _load_classifier(cfg):
    path = resolve_weights(CLASSIFIER_WEIGHTS, cfg["CLASSIFIER_WEIGHTS"])
    from latte.segmentation.classifier import load_classifier

    return load_classifier(path, cfg["DEVICE"])


def _warm_in(app: Flask):
    """The frame cache's ``warm``: a frame made ready as the routes would, in the app's context."""
    def warm(served) -> None:
        from app.api.frame_data import make_ready

        with app.app_context():
            make_ready(served)

    return warm


def create_app(config: dict[str, Any] | None = None) -> Flask:
    """Create the app.

    Settings: ``DATA_DIR`` (required: a sequence or a folder of them),
    ``ANNOTATIONS_DIR`` (default ``./annotations``), ``FRAME_CACHE_SIZE`` (frames
    kept loaded, default 8), ``MAX_CONTENT_LENGTH`` (request body limit, 2 MiB),
    ``NODE_MODULES`` (where ``npm ci`` put three.js; default: beside ``app/``),
    ``PAGE_BUNDLE`` ("auto": the built ``static/build/page.js`` while it is newer than every
    module, else the modules; True or False to choose), ``ACCESS_TOKEN`` (every route but
    the static files then asks for it: :mod:`app.access`; default None), ``ALLOWED_HOSTS``
    (host names the server answers to besides the loopback ones; ``["*"]``: any),
    ``SETTINGS_FILE`` (a TOML file of :mod:`latte.settings`; a recording's own ``latte.toml`` goes
    over it for that recording; default None: the defaults).

    Models (see ``latte.segmentation.weights`` for where weights are looked for):
    ``MASKRCNN_WEIGHTS`` and ``CLASSIFIER_WEIGHTS`` (files; default: the environment
    variables, then torchvision's cache; the server never downloads them: ``latte weights
    download`` does), ``MIN_SCORE`` (Mask R-CNN, default 0.85), ``DEVICE``
    (default CUDA when there is one, else CPU), ``CACHE_DIR`` (model results per frame,
    default ``<ANNOTATIONS_DIR>/.cache``).
    """
    app = Flask(__name__)
    app.config.from_mapping(
        ANNOTATIONS_DIR="annotations",
        FRAME_CACHE_SIZE=8,
        MAX_CONTENT_LENGTH=2 * 1024 * 1024,
        NODE_MODULES=str(Path(__file__).resolve().parents[1] / "node_modules"),
        MASKRCNN_WEIGHTS=None,
        CLASSIFIER_WEIGHTS=None,
        MIN_SCORE=DEFAULT_MIN_SCORE,
        DEVICE=None,
        CACHE_DIR=None,
        PAGE_BUNDLE="auto",
        SETTINGS_FILE=None,
    )
    if config:
        app.config.from_mapping(config)
    if not app.config.get("DATA_DIR"):
        raise ValueError("DATA_DIR is required: the folder holding the recordings")

    from app import access, errors, frames, jobs, state, worlds
    from app.api import annotations, classes, frame_data, fusion, page, point_labels, sequences, tracks, world
    from app.api import jobs as job_routes

    cfg = app.config
    # Relative settings mean the working directory (Flask would take its package folder).
    for key in ("DATA_DIR", "ANNOTATIONS_DIR", "CACHE_DIR", "MASKRCNN_WEIGHTS", "CLASSIFIER_WEIGHTS", "SETTINGS_FILE"):
        if cfg.get(key):
            cfg[key] = str(Path(cfg[key]).expanduser().absolute())
    store = AnnotationStore(Path(cfg["ANNOTATIONS_DIR"]))
    dataset = Dataset.discover(Path(cfg["DATA_DIR"]))
    base = load_settings(Path(cfg["SETTINGS_FILE"]) if cfg.get("SETTINGS_FILE") else None)
    per_recording = {seq.id: base.for_recording(seq.root) for seq in dataset.sequences.values()}
    app.extensions["latte"] = state.LatteState(
        dataset=dataset,
        store=store,
        frames=frames.FrameCache(int(cfg["FRAME_CACHE_SIZE"]), per_recording.__getitem__, warm=_warm_in(app)),
        segmenter=ModelSlot(lambda: _load_maskrcnn(cfg)),
        classifier=ModelSlot(lambda: _load_classifier(cfg)),
        cache_dir=(cache := Path(cfg["CACHE_DIR"] or Path(cfg["ANNOTATIONS_DIR"]) / ".cache")),
        poses=PoseJobs(cache),
        review=ReviewIndex(store),
        jobs=jobs.Jobs(describe_error=errors.describe),
        settings=per_recording,
        learner=PriorLearner(store, lambda: list(dataset.sequences)),
        proposal_learner=ProposalLearner(store, lambda: list(dataset.sequences)),
        defaults=base,
        world_labels=WorldLabelStore(Path(cfg["ANNOTATIONS_DIR"])),
        worlds=worlds.WorldCache(),
    )
    app.json.sort_keys = False
    errors.init_app(app)
    access.init_app(app)
    app.register_blueprint(sequences.bp)
    app.register_blueprint(classes.bp)
    app.register_blueprint(tracks.bp)
    app.register_blueprint(frame_data.bp)
    app.register_blueprint(annotations.bp)
    app.register_blueprint(fusion.bp)
    app.register_blueprint(point_labels.bp)
    app.register_blueprint(world.bp)
    app.register_blueprint(page.bp)
    app.register_blueprint(job_routes.bp)
    return app
