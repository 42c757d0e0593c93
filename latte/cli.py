"""The ``latte`` command's library half (export, import, prelabel, poses, weights); ``app.cli`` adds the server.

Run as ``latte`` (``app.cli``, which adds ``serve`` and ``demo``); ``main`` here takes the
library's commands only, so that nothing in ``latte`` imports the web app.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np


def path_arg(value: str) -> Path:
    """A path from the command line, made absolute against the working directory now.

    The server and its libraries never see a relative path: Flask resolves those against
    its package folder, not the folder the user typed them in.
    """
    return Path(value).expanduser().absolute()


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


def _export(data: Path, annotations: Path, fmt: str, out: Path, sequences: list[str] | None,
            verified_only: bool = False) -> int:
    from latte.atomic import atomic_write
    from latte.dataset import Dataset
    from latte.exchange import export_sequence
    from latte.store import AnnotationStore

    dataset = Dataset.discover(data)
    store = AnnotationStore(annotations)
    wanted = sequences or list(dataset.sequences)
    written = 0
    for seq_id in wanted:
        result = export_sequence(dataset, store, seq_id, fmt, verified_only)
        for name, payload in result.files.items():
            path = out / seq_id / name
            path.parent.mkdir(parents=True, exist_ok=True)
            atomic_write(path, payload)
            written += 1
        for note in result.notes:
            print(f"  not written: {note}")
        for remark in result.remarks:
            print(f"  written: {remark}")
        print(f"{seq_id}: {len(result.files)} file(s), {len(result.notes)} box(es) left out")
        if result.summary():
            print(f"  {result.summary()}")
    print(f"{written} file(s) under {out.resolve()}")
    return 0


def _import(data: Path, annotations: Path, fmt: str, sequence: str, labels: Path | None, force: bool) -> int:
    from latte.dataset import Dataset
    from latte.exchange import import_sequence
    from latte.store import AnnotationStore

    result = import_sequence(Dataset.discover(data), AnnotationStore(annotations), sequence, fmt, labels, force)
    for note in result.notes:
        print(f"  {note}")
    print(f"{sequence}: imported {len(result.imported)} frame(s) into {annotations.resolve()}")
    return 0


def _each_sequence(wanted: list[str], run, summary) -> int:
    """``run(sequence id)`` for each sequence, printing its failures and ``summary(result)``; 130 when
    interrupted (the frames done are kept), 1 when a frame failed, else 0."""
    failed = 0
    for seq_id in wanted:
        try:
            result = run(seq_id)
        except KeyboardInterrupt:
            print(f"\n{seq_id}: interrupted; the frames done are saved, run the same command again to go on",
                  file=sys.stderr)
            return 130
        for frame_id, why in result.failed:
            print(f"  {frame_id}: {why}", file=sys.stderr)
        failed += len(result.failed)
        print(f"{seq_id}: {summary(result)}")
    return 1 if failed else 0


def _propose_summary(r) -> str:
    return (f"{r.boxes} box(es) proposed in {len(r.written)} frame(s) ({r.with_masks} with camera masks), "
            f"{len(r.saved_before)} with saved work left alone, {len(r.empty)} with nothing to propose, "
            f"{len(r.failed)} failed")


def _propose(dataset, store, wanted: list[str]) -> int:
    from latte.prelabel import propose_sequence

    return _each_sequence(wanted, lambda seq_id: propose_sequence(dataset, store, seq_id), _propose_summary)


def _prelabel(args: argparse.Namespace) -> int:
    from latte.dataset import Dataset
    from latte.prelabel import prelabel_sequence
    from latte.segmentation.maskrcnn import load_maskrcnn
    from latte.segmentation.weights import CheckpointError, WeightsUnavailable
    from latte.store import AnnotationStore

    dataset = Dataset.discover(args.data)
    wanted = args.sequence or list(dataset.sequences)
    for seq_id in wanted:
        dataset.sequence(seq_id)  # unknown ids fail before the model loads
    if args.ray:
        return _prelabel_on_ray(args, dataset, wanted)
    try:
        segmenter = load_maskrcnn(args.maskrcnn_weights, args.min_score, args.device)
    except (WeightsUnavailable, CheckpointError) as exc:
        if not args.boxes:
            print(f"latte prelabel: {exc}", file=sys.stderr)
            return 2
        print(f"no Mask R-CNN ({str(exc)[:120]}...): proposals from the masks files there are and the points")
        return _propose(dataset, AnnotationStore(args.annotations), wanted)
    print(f"Mask R-CNN {segmenter.tag} on {segmenter.device}, minimum score {segmenter.min_score:g}")
    code = _each_sequence(wanted, lambda seq_id: prelabel_sequence(
        dataset, seq_id, segmenter, overwrite=args.overwrite, describe=segmenter.tag), _summary)
    if code == 130 or not args.boxes:
        return code
    return max(code, _propose(dataset, AnnotationStore(args.annotations), wanted))


def _summary(r) -> str:
    return (f"{len(r.written)} frame(s) segmented ({r.instances} instances), {len(r.skipped)} already done, "
            f"{len(r.no_image)} without an image, {len(r.failed)} failed")


def _prelabel_on_ray(args: argparse.Namespace, dataset, wanted: list[str]) -> int:
    from latte.ray_prelabel import ClusterError, ray_prelabel
    from latte.segmentation.weights import MASKRCNN_WEIGHTS, WeightsUnavailable, resolve_weights
    from latte.store import AnnotationStore

    try:
        weights = resolve_weights(MASKRCNN_WEIGHTS, args.maskrcnn_weights)  # fails here, not on every worker
    except WeightsUnavailable as exc:
        print(f"latte prelabel: {exc}", file=sys.stderr)
        return 2
    print(f"Mask R-CNN {weights.name} on Ray ({args.ray}): {args.workers} worker(s)"
          + (f", {args.gpus_per_worker:g} GPU each" if args.gpus_per_worker else ", CPU"))
    try:
        results = ray_prelabel(dataset, wanted, weights, args.min_score, args.device, args.ray, args.workers,
                               args.gpus_per_worker, args.overwrite,
                               store=AnnotationStore(args.annotations) if args.boxes else None)
    except ClusterError as exc:
        print(f"latte prelabel: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("\ninterrupted; the frames done are saved, run the same command again to go on", file=sys.stderr)
        return 130
    code = _each_sequence(wanted, results.segmented.__getitem__, _summary)  # the same report as a local run's
    if results.proposed is None:
        return code
    return max(code, _each_sequence(wanted, results.proposed.__getitem__, _propose_summary))


def _history(args: argparse.Namespace) -> int:
    from latte.dataset import Dataset
    from latte.store import AnnotationStore

    dataset = Dataset.discover(args.data)
    seq = dataset.sequence(args.sequence)
    frames = [seq.frame(args.frame).frame_id] if args.frame else seq.frame_ids
    store = AnnotationStore(args.annotations)
    saved = store.revisions(seq.id)
    shown = 0
    for frame in frames:
        if saved.get(frame, 0) == 0:
            continue
        for r in store.revision_list(seq.id, frame):
            print(f"{frame}  revision {r['revision']:>3}  {r['time'] or '?':<25}  {r['user'] or '(no name)':<20}  "
                  f"{r['boxes']} box(es)")
            shown += 1
    if not shown:
        print(f"{seq.id}: nothing saved" + (f" in {args.frame}" if args.frame else ""))
    return 0


def _poses(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from latte.dataset import Dataset
    from latte.tracking.poses import cached_poses, oxts_poses, sequence_poses

    dataset = Dataset.discover(args.data)
    wanted = args.sequence or list(dataset.sequences)
    sequences = [dataset.sequence(s) for s in wanted]  # unknown ids fail before any work
    cache = args.annotations / ".cache"  # where the server keeps them too
    for seq in sequences:
        if not seq.is_sequence:
            print(f"{seq.id}: a set of unrelated frames, no poses")
            continue
        if oxts_poses(seq) is not None:
            print(f"{seq.id}: OXTS poses, nothing to compute")
            continue
        if cached_poses(cache, seq) is not None:
            print(f"{seq.id}: odometry already computed")
            continue
        with tqdm(total=len(seq.frames), desc=seq.id, unit="frame") as bar:
            def step(done: int, total: int, bar=bar) -> None:
                bar.update(done - bar.n)

            try:
                poses = sequence_poses(seq, cache, step)
            except KeyboardInterrupt:
                print(f"\ninterrupted: {seq.id} not saved (odometry runs over the whole sequence)", file=sys.stderr)
                return 130
        end = poses.poses[seq.frames[-1].frame_id]
        print(f"{seq.id}: {len(poses.poses)} poses, {float(np.linalg.norm(end[:3, 3])):.1f} m travelled, "
              f"saved under {cache / 'poses'}")
    return 0


def _track(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from latte.dataset import Dataset
    from latte.frame import SensorCache
    from latte.store import AnnotationStore
    from latte.tracking.poses import sequence_poses
    from latte.tracking.sequence import track_through

    dataset = Dataset.discover(args.data)
    seq = dataset.sequence(args.sequence)
    seq.frame(args.from_frame)  # an unknown frame fails before any work
    if not seq.is_sequence:
        raise ValueError(f"{seq.id} is a set of unrelated frames: nothing is tracked between them")
    with tqdm(total=len(seq.frames), desc="poses", unit="frame", leave=False) as bar:
        poses = sequence_poses(seq, args.annotations / ".cache", lambda done, _total: bar.update(done - bar.n))
    with tqdm(total=args.frames, desc=f"tracking from {args.from_frame}", unit="frame") as bar:
        sensors = SensorCache()  # the recording's sensor, measured once
        result = track_through(dataset, AnnotationStore(args.annotations), lambda r: sensors.read(r).index,
                               seq.id, args.from_frame, args.frames, -1 if args.backward else 1,
                               set(args.track) if args.track else None, poses,
                               lambda done, _total: bar.update(done - bar.n))
    for tid, frame in sorted(result.lost.items()):
        print(f"  track {tid} lost at {frame} (its predicted box is saved there; check it)")
    for note in result.notes:
        print(f"  {note}")
    print(f"{seq.id}: {len(result.frames)} frame(s) saved ({poses.source} poses), {len(result.lost)} track(s) lost")
    return 0


def _weights(args: argparse.Namespace) -> int:
    from latte.segmentation.weights import DOWNLOADABLE, WeightsUnavailable, download_weights

    wanted = [key for key in DOWNLOADABLE if getattr(args, key)]
    if not wanted:
        print("latte weights download: name what to fetch: " + ", ".join(f"--{k}" for k in DOWNLOADABLE),
              file=sys.stderr)
        return 2
    failed = 0
    for key in wanted:
        source = DOWNLOADABLE[key]
        if source.cache_path.is_file():
            print(f"{source.model}: already in {source.cache_path}")
            continue
        print(f"{source.model}: downloading {source.url}")
        try:
            path = download_weights(source)
        except WeightsUnavailable as exc:
            print(f"latte weights download: {exc}", file=sys.stderr)
            failed += 1
            continue
        print(f"{source.model}: saved as {path}")
    return 1 if failed else 0


def int_arg(lo: int, hi: int | None = None):
    """An argparse type: a whole number from ``lo`` (to ``hi``), else a message saying so."""
    def parse(value: str) -> int:
        try:
            n = int(value)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a whole number: {value!r}") from None
        if n < lo or (hi is not None and n > hi):
            raise argparse.ArgumentTypeError(f"at least {lo}, got {n}" if hi is None else
                                             f"between {lo} and {hi}, got {n}")
        return n
    return parse


def add_model_args(parser: argparse.ArgumentParser, classifier: bool = True) -> None:
    from latte.segmentation.base import DEFAULT_MIN_SCORE  # a constant: no model library loads
    group = parser.add_argument_group(
        "models", "weights come from these flags, else LATTE_MASKRCNN_WEIGHTS / LATTE_CLASSIFIER_WEIGHTS, else "
                  "torchvision's cache ($TORCH_HOME/hub/checkpoints, where `latte weights download` puts them)")
    group.add_argument("--maskrcnn-weights", type=path_arg, metavar="FILE",
                       help="Mask R-CNN weights: torchvision's maskrcnn_resnet50_fpn state dict or a retrained "
                            "checkpoint from tools.detection.train")
    if classifier:
        group.add_argument("--classifier-weights", type=path_arg, metavar="FILE",
                           help="Inception v3 ImageNet weights for the crop classifier")
    group.add_argument("--min-score", type=float, default=DEFAULT_MIN_SCORE,
                       help=f"Mask R-CNN detections below this score are dropped (default: {DEFAULT_MIN_SCORE})")
    group.add_argument("--device", help="cpu, cuda or cuda:N (default: CUDA when there is one)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="latte", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = parser.add_subparsers(dest="command", required=True)
    parser.commands = sub  # app.cli adds the server's commands here

    from latte.labels.formats import FORMATS as formats
    export = sub.add_parser("export", help="write saved annotations as label files",
                            description="Write the saved annotations of each sequence under OUT/<sequence>/: "
                                        "kitti (label_2/<frame>.txt), kitti_tracking (label_02/<sequence>.txt) "
                                        "or json (the tool's own, lossless). Boxes without a label are reported, "
                                        "not written.")
    export.add_argument("--data", type=path_arg, required=True, help="the recordings")
    export.add_argument("--annotations", type=path_arg, default="annotations", help="saved annotations")
    export.add_argument("--format", choices=formats, default="kitti")
    export.add_argument("--out", type=path_arg, required=True, help="folder to write into")
    export.add_argument("--sequence", action="append", help="a sequence id (repeatable; default: all)")
    export.add_argument("--verified-only", action="store_true",
                        help="write only checked boxes: verified, drawn by hand or imported (tracked, proposed, "
                             "interpolated and one-clicked boxes nobody verified are left out and counted)")

    imp = sub.add_parser("import", help="start a sequence's annotations from existing labels",
                         description="Import KITTI label_2 files, a KITTI tracking label_02 file or a json export "
                                     "as the starting annotations of a sequence. Frames with saved work are "
                                     "left alone unless --force (the old revision stays in the history).")
    imp.add_argument("--data", type=path_arg, required=True, help="the recordings")
    imp.add_argument("--annotations", type=path_arg, default="annotations", help="saved annotations")
    imp.add_argument("--sequence", required=True, help="the sequence id to import into")
    imp.add_argument("--format", choices=formats, default="kitti")
    imp.add_argument("--labels", type=path_arg,
                     help="label_2 folder, label_02 file or json file (default for kitti: the recording's label_2)")
    imp.add_argument("--force", action="store_true", help="import over frames that have saved work")

    pre = sub.add_parser("prelabel", help="run Mask R-CNN over sequences, writing instances/<frame>.json",
                         formatter_class=argparse.RawDescriptionHelpFormatter,
                         description="Segment every frame image of the sequences with Mask R-CNN and write the "
                                     "instances as COCO files (RLE masks, scores) at "
                                     "<sequence folder>/instances/<frame>.json, where the tool reads them as "
                                     "precomputed masks. Frames that have a file are skipped: an interrupted "
                                     "run continues where it stopped.")
    pre.add_argument("--data", type=path_arg, required=True, help="the recordings")
    pre.add_argument("--sequence", action="append", help="a sequence id (repeatable; default: all)")
    pre.add_argument("--overwrite", action="store_true", help="segment frames that already have a file again")
    pre.add_argument("--boxes", action="store_true",
                     help="then save whole-frame box proposals (source auto, unverified) as the first revision of "
                          "every frame without saved work; without Mask R-CNN weights, from the masks files there "
                          "are and the points")
    pre.add_argument("--annotations", type=path_arg, default="annotations",
                     help="where --boxes saves (default: ./annotations)")
    cluster = pre.add_argument_group(
        "cluster", "run the segmentation on Ray Data (pip install 'latte[cluster]'); the files and the resume "
                   "are the same as a local run's; on a cluster the data must lie on a filesystem every node sees")
    cluster.add_argument("--ray", metavar="local|auto|ADDRESS",
                         help="local: start Ray here with this machine's cores; auto: join the cluster `ray start "
                              "--head` started on this machine; HOST:PORT or ray://HOST:PORT: join that one")
    cluster.add_argument("--workers", type=int_arg(1), default=2,
                         help="Ray workers, each with its own copy of the model (default: 2)")
    cluster.add_argument("--gpus-per-worker", type=float, default=0.0, metavar="G",
                         help="GPUs each worker reserves (default: 0, CPU); fractions share a GPU")
    add_model_args(pre, classifier=False)

    hist = sub.add_parser("history", help="who saved each revision of a sequence's frames, and when",
                          description="Print every saved revision of the frames (oldest first): the time (UTC), "
                                      "the annotator who saved it and its number of boxes. An old revision is "
                                      "restored in the page (Frames: history) or with POST .../restore.")
    hist.add_argument("--data", type=path_arg, required=True, help="the recordings")
    hist.add_argument("--annotations", type=path_arg, default="annotations",
                      help="where the annotations are (default: ./annotations)")
    hist.add_argument("--sequence", required=True, help="the sequence id")
    hist.add_argument("--frame", help="one frame (default: every saved frame)")

    poses = sub.add_parser("poses", help="compute each sequence's sensor poses (LiDAR odometry) ahead of time",
                           description="Where a drive has no OXTS, the sensor's poses come from LiDAR odometry "
                                       "(KISS-ICP, about 20 ms a frame here): tracking keeps parked cars still "
                                       "while the ego car moves. The server computes them in the background on "
                                       "first use; this command does it ahead of time, with a progress bar, into "
                                       "<annotations>/.cache/poses/<sequence>.json (recomputed when the scans "
                                       "change). Drives with OXTS and sets of unrelated frames are skipped.")
    poses.add_argument("--data", type=path_arg, required=True, help="the recordings")
    poses.add_argument("--sequence", action="append", help="a sequence id (repeatable; default: all)")
    poses.add_argument("--annotations", type=path_arg, default="annotations",
                       help="whose .cache/poses keeps them (default: ./annotations; the server's --annotations)")

    track = sub.add_parser("track", help="carry a frame's tracks through the next (or previous) frames, saving each",
                           description="Track the saved boxes of --from through the next --frames frames (--backward: "
                                       "the previous ones), with the sensor's poses (OXTS, else odometry, computed "
                                       "first if needed). Each frame is saved as a new revision as it is reached; "
                                       "its own boxes stay and continue their tracks. A track that is not re-found "
                                       "keeps its predicted box there and stops; the command says where.")
    track.add_argument("--data", type=path_arg, required=True, help="the recordings")
    track.add_argument("--annotations", type=path_arg, default="annotations", help="saved annotations")
    track.add_argument("--sequence", required=True, help="the sequence id")
    track.add_argument("--from", dest="from_frame", required=True, help="the frame whose boxes are carried")
    track.add_argument("--frames", type=int, default=10, help="how many frames to carry them (default: 10)")
    track.add_argument("--backward", action="store_true", help="towards the start of the sequence")
    track.add_argument("--track", type=int, action="append", help="a track id to carry (repeatable; default: all)")

    weights = sub.add_parser("weights", help="download model weights into torchvision's cache",
                             description="Model weights are never downloaded by the server or by prelabel; this "
                                         "command fetches torchvision's files into torchvision's cache "
                                         "($TORCH_HOME/hub/checkpoints), where every command finds them.")
    wsub = weights.add_subparsers(dest="action", required=True)
    download = wsub.add_parser("download", help="fetch torchvision's weights files",
                               description="Fetch torchvision's weights files from torchvision's own URLs into its "
                                           "cache; files already there are kept. Example: "
                                           "latte weights download --maskrcnn --classifier")
    download.add_argument("--maskrcnn", action="store_true", help="Mask R-CNN (maskrcnn_resnet50_fpn, COCO), 170 MB")
    download.add_argument("--classifier", action="store_true", help="Inception v3 (ImageNet), the crop classifier")
    download.add_argument("--resnet50", action="store_true",
                          help="ResNet-50 (ImageNet), the retraining tool's --start imagenet")
    return parser


def main(argv: list[str] | None = None) -> int:
    """The library's commands (export, import, prelabel, weights); ``app.cli`` adds serve and demo."""
    return run(build_parser().parse_args(argv))


def run(args: argparse.Namespace) -> int:
    """Carry out a parsed library command; 2 with a message for bad input."""
    if args.command == "weights":
        return _weights(args)
    from latte.dataset import DatasetError, UnknownIdError
    from latte.exchange import ExchangeError
    from latte.store import StoreError

    try:
        if args.command == "export":
            return _export(args.data, args.annotations, args.format, args.out, args.sequence, args.verified_only)
        if args.command == "prelabel":
            return _prelabel(args)
        if args.command == "poses":
            return _poses(args)
        if args.command == "history":
            return _history(args)
        if args.command == "track":
            return _track(args)
        return _import(args.data, args.annotations, args.format, args.sequence, args.labels, args.force)
    except (DatasetError, UnknownIdError, ExchangeError, StoreError, ValueError, OSError) as exc:
        print(f"latte {args.command}: {exc}", file=sys.stderr)
        return 2
