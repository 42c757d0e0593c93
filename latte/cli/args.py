"""Argument types and the library's parser: every command's options, help that helps."""

from __future__ import annotations

import argparse
from pathlib import Path


def path_arg(value: str) -> Path:
    """A path from the command line, made absolute against the working directory now.

    The server and its libraries never see a relative path: Flask resolves those against
    its package folder, not the folder the user typed them in.
    """
    return Path(value).expanduser().absolute()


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


def config_arg(parser: argparse.ArgumentParser) -> None:
    """Add ``--config FILE``: a TOML file of public settings (``latte settings`` lists them)."""
    parser.add_argument("--config", type=path_arg, default=None, metavar="FILE",
                        help="a TOML file of settings over the defaults (`latte settings` prints them all); a "
                             "recording's own latte.toml goes over it for that recording")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="latte", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = parser.add_subparsers(dest="command", required=True)
    parser.commands = sub  # app.cli adds the server's commands here

    from latte.labels.formats import FORMATS as formats
    export = sub.add_parser("export", help="write saved annotations as label files",
                            description="Write the saved annotations of each sequence under OUT/<sequence>/: "
                                        "kitti (label_2/<frame>.txt), kitti_tracking (label_02/<sequence>.txt), "
                                        "json (the tool's own, lossless), sustechpoints (label/<frame>.json) or "
                                        "semantickitti (labels/<frame>.label, point-wise: OUT as SemanticKITTI's "
                                        "sequences/ folder). Boxes without a label are reported, not written.")
    export.add_argument("--data", type=path_arg, required=True, help="the recordings")
    export.add_argument("--annotations", type=path_arg, default="annotations", help="saved annotations")
    export.add_argument("--format", choices=formats, default="kitti")
    export.add_argument("--out", type=path_arg, required=True, help="folder to write into")
    export.add_argument("--sequence", action="append", help="a sequence id (repeatable; default: all)")
    export.add_argument("--verified-only", action="store_true",
                        help="write only checked boxes: verified, drawn by hand or imported (tracked, proposed, "
                             "interpolated and one-clicked boxes nobody verified are left out and counted)")
    export.add_argument("--with-scans", action="store_true",
                        help="semantickitti: copy each frame's scan beside its labels as velodyne/<frame>.bin; "
                             "sustechpoints: write each scan as lidar/<frame>.pcd with its points' label and "
                             "instance fields")

    imp = sub.add_parser("import", help="start a sequence's annotations from existing labels",
                         description="Import KITTI label_2 files, a KITTI tracking label_02 file or a json export "
                                     "as the starting annotations of a sequence. Frames with saved work are "
                                     "left alone unless --force (the old revision stays in the history).")
    imp.add_argument("--data", type=path_arg, required=True, help="the recordings")
    imp.add_argument("--annotations", type=path_arg, default="annotations", help="saved annotations")
    imp.add_argument("--sequence", required=True, help="the sequence id to import into")
    imp.add_argument("--format", choices=formats, default="kitti")
    imp.add_argument("--labels", type=path_arg,
                     help="label_2 folder, label_02 file, json file, SUSTechPOINTS label folder or folder of "
                          "SemanticKITTI .label files (default for kitti: the recording's label_2; for "
                          "semantickitti: its labels/)")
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
    config_arg(pre)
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
    config_arg(track)

    learn = sub.add_parser("learn", help="print what the tool learned from the boxes checked in a project",
                           description="Learn from every saved frame of an annotations folder and print, per "
                                       "class, the size prior in force and where it comes from: once 5 objects "
                                       "of a class are checked (verified, drawn by hand or imported; a track "
                                       "counts once), their median size, with its spread. The server learns "
                                       "the same as boxes are saved; the page's Objects: sizes sets a class "
                                       "back to its default. Then the proposals: how many the annotator kept "
                                       "and deleted, and how well the model retrained on them tells the two "
                                       "apart (5-fold cross-validation).")
    learn.add_argument("--annotations", type=path_arg, default="annotations",
                       help="the project's annotations folder (default: ./annotations)")
    config_arg(learn)

    settings = sub.add_parser("settings", help="print the public settings in force, and where each came from",
                              description="Print every public setting (latte.settings: about two dozen, in "
                                          "groups) as TOML, as the defaults, a --config file and a recording's "
                                          "own latte.toml make them; a setting's source is said beside it.")
    config_arg(settings)
    settings.add_argument("--data", type=path_arg, help="the recordings, to read the --sequence's own latte.toml")
    settings.add_argument("--sequence", help="the recording whose settings to print (needs --data)")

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
