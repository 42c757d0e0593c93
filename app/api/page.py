"""The page and its vendored three.js modules, served from a fixed list (never from request paths)."""

from __future__ import annotations

from pathlib import Path

from flask import Blueprint, current_app, render_template, send_file

from app.errors import ApiError

bp = Blueprint("page", __name__)

# The only files /vendor serves: name -> path inside node_modules/three.
VENDOR = {
    "three.module.js": "build/three.module.js",
    "three.core.js": "build/three.core.js",
    "OrbitControls.js": "examples/jsm/controls/OrbitControls.js",
}


# Every module of the page, preloaded by the page so that the browser fetches them at once
# instead of one import level after another (a fixed list, read once from the package).
STATIC = Path(__file__).resolve().parents[1] / "static"
MODULES = sorted(p.relative_to(STATIC).as_posix() for p in (STATIC / "js").rglob("*.js"))


@bp.get("/")
def index() -> str:
    return render_template("index.html", modules=MODULES, vendor=sorted(VENDOR))


@bp.get("/vendor/three/<name>")
def vendor(name: str):
    if name not in VENDOR:
        raise ApiError(404, "not_found", f"no vendored file {name!r:.60}")
    path = Path(current_app.config["NODE_MODULES"]) / "three" / VENDOR[name]
    if not path.is_file():
        raise ApiError(503, "missing_dependency",
                       f"{path} is missing: run `npm ci` (or `make install`) to install three.js")
    return send_file(path, mimetype="text/javascript", max_age=3600)
