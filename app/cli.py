"""The ``latte`` command: serve recordings for annotation, try the tool on synthetic demo data,
and the library's commands (export, import, prelabel, weights; see :mod:`latte.cli`).

Examples::

    latte serve --data ~/kitti/raw/2011_09_26 --annotations ~/labels
    latte serve --data ../shared/data            # every recording found under the folder
    latte demo                                   # make demo_data/ if missing, then serve it
    latte export --data ../shared/data --annotations labels --format kitti --out export/
    latte import --data ../shared/data --annotations labels --sequence object-training --format kitti
    latte prelabel --data ../shared/data --sequence object-training --maskrcnn-weights maskrcnn.pth
    latte weights download --maskrcnn --classifier   # torchvision's files, into its cache

Model weights (Mask R-CNN, the Inception v3 crop classifier) come from --maskrcnn-weights /
--classifier-weights, else LATTE_MASKRCNN_WEIGHTS / LATTE_CLASSIFIER_WEIGHTS, else torchvision's
cache (where `latte weights download` puts them).  Nothing downloads on its own.  Without
weights the tool still works: recordings with instances/<frame>.json files use those masks.

The server binds to 127.0.0.1 unless ``--host`` says otherwise.  It is waitress (threads, a
request size limit, Ctrl+C or SIGTERM finish the requests under way first); ``--dev`` runs
Flask's development server with its reloader instead.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from latte import cli as library


def _model_settings(args: argparse.Namespace) -> dict:
    return {"MASKRCNN_WEIGHTS": args.maskrcnn_weights, "CLASSIFIER_WEIGHTS": args.classifier_weights,
            "MIN_SCORE": args.min_score, "DEVICE": args.device, "SETTINGS_FILE": args.config}


def _serve(data: Path, annotations: Path, host: str, port: int, models: dict, dev: bool = False,
           threads: int = 8, token: str | None = None) -> int:
    import os

    from app import create_app  # heavy imports only when serving: --help stays instant
    from app.access import is_loopback, new_token
    from latte.dataset import DatasetError
    from latte.settings import SettingsError

    token = token if token is not None else os.environ.get("LATTE_TOKEN")
    if token is not None and len(token) < 16:
        print("latte: the access token must be at least 16 characters (--token or LATTE_TOKEN)", file=sys.stderr)
        return 2
    if token is None and not is_loopback(host):
        token = new_token()  # beyond loopback nobody gets in without it
    try:
        wildcard = host in ("0.0.0.0", "::", "")  # any of the machine's names: the token guards it
        app = create_app({"DATA_DIR": str(data), "ANNOTATIONS_DIR": str(annotations), "ACCESS_TOKEN": token,
                          "ALLOWED_HOSTS": ["*"] if wildcard else [host], **models})
    except (DatasetError, SettingsError) as exc:
        print(f"latte: {exc}", file=sys.stderr)
        return 2
    dataset = app.extensions["latte"].dataset
    if not dataset.sequences:
        print(f"latte: no KITTI object, KITTI raw or LATTE recordings found under {data}", file=sys.stderr)
        return 2
    for seq in dataset.sequences.values():
        print(f"  {seq.id}: {len(seq.frames)} frames ({seq.layout})")
    import threading

    from latte.compiled import warm_up

    # The compiled kernels (the ground's, one-click's): compiled (first run after an install) or
    # loaded while the page opens, not on its first frame or click.
    threading.Thread(target=warm_up, name="latte-warm-up", daemon=True).start()
    print(f"annotations are saved under {annotations.resolve()}")
    if dev:  # Flask's development server, restarted on every code change
        query = f"?token={token}" if token else ""
        print(f"open http://{host}:{port}/{query} in a browser (Ctrl+C stops; development server)", flush=True)
        app.run(host=host, port=port, threaded=True, use_reloader=True)
        return 0
    from app.server import Server

    try:
        server = Server(app, host, port, threads=threads)
    except OSError as exc:
        print(f"latte: cannot listen on {host}:{port}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    query = f"?token={token}" if token else ""
    print(f"open {server.url}/{query} in a browser (Ctrl+C stops)", flush=True)
    server.serve_forever(handle_signals=True)
    print("stopped: every request under way was answered", flush=True)
    return 0


def _server_args(parser: argparse.ArgumentParser) -> None:
    library.config_arg(parser)
    parser.add_argument("--threads", type=library.int_arg(1, 256), default=8,
                        help="requests served at once by the production server (default: 8)")
    parser.add_argument("--dev", action="store_true",
                        help="Flask's development server with its reloader instead (for work on the code)")
    parser.add_argument("--token", help="the access token every request must carry (default: LATTE_TOKEN; beyond "
                                        "127.0.0.1 one is made and printed in the URL to open; on loopback none)")


def build_parser() -> argparse.ArgumentParser:
    parser = library.build_parser()
    parser.description = __doc__
    sub = parser.commands
    serve = sub.add_parser("serve", help="serve recordings for annotation",
                           description="Serve every recording found under --data at http://HOST:PORT/.")
    serve.add_argument("--data", type=library.path_arg, required=True, help="a recording, or a folder holding several")
    serve.add_argument("--annotations", type=library.path_arg, default="annotations",
                       help="where annotations are saved (default: ./annotations)")
    serve.add_argument("--host", default="127.0.0.1", help="interface to bind (default: 127.0.0.1)")
    serve.add_argument("--port", type=int, default=5000, help="port (default: 5000; 0: any free port, printed)")
    _server_args(serve)
    library.add_model_args(serve)

    demo = sub.add_parser("demo", help="make synthetic demo data if missing, then serve it",
                          description="Write a synthetic 10-frame recording (once) and serve it.")
    demo.add_argument("--dir", type=library.path_arg, default="demo_data",
                      help="demo data folder (default: ./demo_data)")
    demo.add_argument("--annotations", type=library.path_arg, default="demo_annotations",
                      help="where annotations are saved (default: ./demo_annotations)")
    demo.add_argument("--host", default="127.0.0.1", help="interface to bind (default: 127.0.0.1)")
    demo.add_argument("--port", type=int, default=5000, help="port (default: 5000; 0: any free port, printed)")
    _server_args(demo)
    library.add_model_args(demo)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.command == "serve":
        return _serve(args.data, args.annotations, args.host, args.port, _model_settings(args), args.dev,
                      args.threads, args.token)
    if args.command == "demo":
        return _serve(library.make_demo_data(args.dir), args.annotations, args.host, args.port,
                      _model_settings(args), args.dev, args.threads, args.token)
    return library.run(args)
