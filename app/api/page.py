"""The page and its vendored three.js modules, served from a fixed list (never from request paths)."""

from __future__ import annotations

import base64
import hashlib
import json
from pathlib import Path

from flask import Blueprint, current_app, make_response, render_template, send_file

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
BUNDLE = "build/page.js"  # `npm run build` (make install): the modules and three.js in one minified file


def bundle_is_fresh() -> bool:
    """The bundle exists and no module is newer: an edited module is served as it is, never a stale build."""
    bundle = STATIC / BUNDLE
    if not bundle.is_file():
        return False
    built = bundle.stat().st_mtime
    return all((STATIC / m).stat().st_mtime <= built for m in MODULES)


# The modules' import map: the one inline script the page has (without the bundle), allowed by its hash.
IMPORTMAP = json.dumps({"imports": {"three": "/vendor/three/three.module.js",
                                    "three/addons/OrbitControls.js": "/vendor/three/OrbitControls.js"}})
IMPORTMAP_HASH = "sha256-" + base64.b64encode(hashlib.sha256(IMPORTMAP.encode()).digest()).decode()
# Only the app's own origin: no inline script (but the import map, by its hash), no other site,
# no framing.  Images also from data: URLs (the camera crops and masks the API sends).
CSP = ("default-src 'self'; script-src 'self' '{hash}'; style-src 'self'; img-src 'self' data: blob:; "
       "connect-src 'self'; object-src 'none'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'")


@bp.get("/")
def index():
    use = current_app.config["PAGE_BUNDLE"]
    bundled = bundle_is_fresh() if use == "auto" else bool(use)
    response = make_response(render_template("index.html", modules=MODULES, vendor=sorted(VENDOR),
                                             bundle=BUNDLE if bundled else None, importmap=IMPORTMAP))
    response.headers["Content-Security-Policy"] = CSP.format(hash=IMPORTMAP_HASH)
    return response


@bp.get("/vendor/three/<name>")
def vendor(name: str):
    if name not in VENDOR:
        raise ApiError(404, "not_found", f"no vendored file {name!r:.60}")
    path = Path(current_app.config["NODE_MODULES"]) / "three" / VENDOR[name]
    if not path.is_file():
        raise ApiError(503, "missing_dependency",
                       f"{path} is missing: run `npm ci` (or `make install`) to install three.js")
    return send_file(path, mimetype="text/javascript", max_age=3600)
