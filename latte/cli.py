"""The ``latte`` command: serve recordings for annotation, or try it on synthetic demo data.

Examples::

    latte serve --data ~/kitti/raw/2011_09_26 --annotations ~/labels
    latte serve --data ../shared/data            # every recording found under the folder
    latte demo                                   # make demo_data/ if missing, then serve it

The server binds to 127.0.0.1 unless ``--host`` says otherwise.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _serve(data: Path, annotations: Path, host: str, port: int) -> int:
    from app import create_app  # heavy imports only when serving: --help stays instant
    from latte.dataset import DatasetError

    try:
        app = create_app({"DATA_DIR": str(data), "ANNOTATIONS_DIR": str(annotations)})
    except DatasetError as exc:
        print(f"latte: {exc}", file=sys.stderr)
        return 2
    dataset = app.extensions["latte"].dataset
    if not dataset.sequences:
        print(f"latte: no KITTI object, KITTI raw or LATTE recordings found under {data}", file=sys.stderr)
        return 2
    for seq in dataset.sequences.values():
        print(f"  {seq.id}: {len(seq.frames)} frames ({seq.layout})")
    print(f"annotations are saved under {annotations.resolve()}")
    print(f"open http://{host}:{port}/ in a browser (Ctrl+C stops)")
    app.run(host=host, port=port, threaded=True)
    return 0


def make_demo_data(folder: Path, frames: int = 10, seed: int = 1) -> Path:
    """Write the synthetic demo sequence under ``folder`` unless it is already there."""
    from latte.synthetic import make_sequence, write_raw_sequence

    marker = folder / ".complete"
    if marker.exists():
        return folder
    print(f"making {frames} synthetic demo frames in {folder} ...")
    scenes = make_sequence(seed=seed, n_frames=frames)
    write_raw_sequence(scenes, folder, date="2000_01_01", drive=1)
    marker.write_text("ok\n")
    return folder


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="latte", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = parser.add_subparsers(dest="command", required=True)

    serve = sub.add_parser("serve", help="serve recordings for annotation",
                           description="Serve every recording found under --data at http://HOST:PORT/.")
    serve.add_argument("--data", type=Path, required=True, help="a recording, or a folder holding several")
    serve.add_argument("--annotations", type=Path, default=Path("annotations"),
                       help="where annotations are saved (default: ./annotations)")
    serve.add_argument("--host", default="127.0.0.1", help="interface to bind (default: 127.0.0.1)")
    serve.add_argument("--port", type=int, default=5000, help="port (default: 5000)")

    demo = sub.add_parser("demo", help="make synthetic demo data if missing, then serve it",
                          description="Write a synthetic 10-frame recording (once) and serve it.")
    demo.add_argument("--dir", type=Path, default=Path("demo_data"), help="demo data folder (default: ./demo_data)")
    demo.add_argument("--annotations", type=Path, default=Path("demo_annotations"),
                      help="where annotations are saved (default: ./demo_annotations)")
    demo.add_argument("--host", default="127.0.0.1", help="interface to bind (default: 127.0.0.1)")
    demo.add_argument("--port", type=int, default=5000, help="port (default: 5000)")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.command == "serve":
        return _serve(args.data, args.annotations, args.host, args.port)
    if args.command == "demo":
        return _serve(make_demo_data(args.dir), args.annotations, args.host, args.port)
    return 2


if __name__ == "__main__":
    sys.exit(main())
