"""Classes: the label classes, their groups and their size priors (learned in this project or the defaults)."""

from __future__ import annotations

from flask import Blueprint, jsonify

from app.api.requests import json_object, require
from app.errors import ApiError
from app.state import get_state
from latte.annotation import ValidationError
from latte.labels.attributes import OCCLUSION_LEVELS
from latte.labels.classes import CLASSES
from latte.oneclick.policy import PEOPLE, VEHICLE_CLASSES
from latte.proposals.config import SURE_SCORE
from latte.provenance import CLICK_REACH

bp = Blueprint("classes", __name__, url_prefix="/api")


@bp.get("/classes")
def classes():
    """``{classes, size_priors, priors, vehicles, people, sure_score, click_reach}``: the label classes, the
    size prior (l, w, h) in force for those that have one, where each comes from (``priors``: per class
    ``{size, source: "learned"|"default", default, learned: {size, spread, objects, boxes}|null, objects,
    min_objects, reset}``; learned from the boxes checked in this project once ``min_objects`` objects of
    the class are), which classes are vehicles and which people, the score from which a proposal is sure
    (the page dims those below it), how far from a click (m) the boxes one-click looks at lie (the
    page sends those only), each class's free ``attributes`` (flag names, the class configuration's)
    and the ``occlusion_levels`` (KITTI's: 0-3 with their names)."""
    state = get_state()
    state.learner.refresh()
    defaults = state.defaults.oneclick.size_priors
    in_force = {k: list(v) for k, v in state.learner.priors(defaults).items()}
    return jsonify({"classes": list(CLASSES), "size_priors": in_force,
                    "priors": state.learner.table(defaults),
                    "vehicles": list(VEHICLE_CLASSES), "people": list(PEOPLE), "sure_score": SURE_SCORE,
                    "click_reach": CLICK_REACH,
                    "attributes": {k: list(v) for k, v in state.defaults.labels.attributes.items()},
                    "occlusion_levels": {str(k): v for k, v in OCCLUSION_LEVELS.items()}})


@bp.post("/classes/<label>/prior")
def set_prior(label: str):
    """``{reset: true|false}`` -> the class's entry of ``priors`` (see ``GET /api/classes``): ``reset`` true sets
    the class back to its default size prior, false lets what is learned shape its boxes again."""
    state = get_state()
    if label not in CLASSES:
        raise ApiError(404, "not_found", f"no class {label!r:.40}; the classes are {', '.join(CLASSES)}")
    reset = require(json_object(), "reset")
    if not isinstance(reset, bool):
        raise ValidationError(f"reset must be true or false, got {reset!r:.40}")
    state.learner.set_reset(label, reset)
    return jsonify(state.learner.table(state.defaults.oneclick.size_priors)[label])
