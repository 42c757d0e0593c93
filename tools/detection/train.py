"""Retrain torchvision's Mask R-CNN on a COCO-format train/val pair, in the seed's two stages.

    python -m tools.detection.train --train-images D/images --train-annotations D/coco_instances.json \\
        --val-images V/images --val-annotations V/coco_instances.json --output runs/rickshaw \\
        --coco-weights maskrcnn_resnet50_fpn_coco-bf2d0c1e.pth

Starts (the seed's ``coco``, ``imagenet`` and ``last``, else from scratch):

- ``--coco-weights FILE`` (or ``--start coco``: ``LATTE_MASKRCNN_WEIGHTS``, else
  torchvision's cache or download): a COCO Mask R-CNN, with new box and mask heads
  for the new classes;
- ``--imagenet-weights FILE`` (or ``--start imagenet``: ``LATTE_RESNET50_WEIGHTS``, else
  torchvision's cache or download): an ImageNet ResNet-50 backbone;
- ``--resume``: ``OUTPUT/last.pth`` of an interrupted run, at the epoch after it;
- none of these: random weights, BatchNorm trained.

Stage 1 trains the heads (FPN, RPN, box and mask heads; the ResNet frozen) for
``--epochs-heads``; stage 2 all layers at a tenth of the learning rate for
``--epochs-all``.  Every epoch writes ``epoch_NNN.pth`` and ``last.pth`` (a checkpoint
the app loads as its Mask R-CNN, class names inside), a row per step in
``losses.csv``, a row per epoch in ``epochs.csv``, TensorBoard logs in ``tensorboard/``
and ``loss_curve.png``.
"""

from __future__ import annotations

import argparse
import csv
import math
import shutil
import sys
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import torch
from torchvision.models.detection.faster_rcnn import FastRCNNPredictor
from torchvision.models.detection.mask_rcnn import MaskRCNNPredictor
from tqdm import tqdm

from latte.atomic import atomic_writer
from latte.segmentation.maskrcnn import (
    MASKRCNN_WEIGHTS,
    MaskRCNNConfig,
    build_maskrcnn,
    default_device,
    read_checkpoint,
    save_checkpoint,
)
from latte.segmentation.weights import (
    RESNET50_WEIGHTS,
    CheckpointError,
    WeightsUnavailable,
    read_weights_file,
    resolve_weights,
    state_dict_in,
)
from tools.detection.data import CocoDataError, CocoInstances, collate

STARTS = ("coco", "imagenet", "last", "scratch")
COCO_START_WEIGHTS = replace(MASKRCNN_WEIGHTS, cli_flag="--coco-weights")
LOSS_KEYS = ("loss_classifier", "loss_box_reg", "loss_mask", "loss_objectness", "loss_rpn_box_reg")


class TrainingError(RuntimeError):
    """Training cannot start or go on; the message says why."""


@dataclass
class TrainConfig:
    """Every knob of a run; the defaults are the seed's where torchvision has the same one."""

    train_images: Path
    train_annotations: Path
    output: Path
    val_images: Path | None = None
    val_annotations: Path | None = None
    start: str = "scratch"
    weights: Path | None = None
    epochs_heads: int = 4
    epochs_all: int = 8
    lr: float = 0.001
    momentum: float = 0.9
    weight_decay: float = 0.0001
    clip: float = 5.0
    min_size: int = 480
    max_size: int = 640
    anchor_sizes: tuple[int, ...] = (8, 16, 32, 64, 128)
    # The model's knobs carry MaskRCNNConfig's names (the checkpoint keeps them so).
    box_batch_size_per_image: int = 32  # RoIs sampled per image for the heads
    box_positive_fraction: float = 0.33
    box_nms_thresh: float = 0.3
    rpn_pre_nms_top_n: int = 6000  # proposals kept before the RPN's NMS, training and inference
    rpn_post_nms_top_n_train: int = 1000
    rpn_post_nms_top_n_test: int = 500
    max_instances: int = 50
    batch_size: int = 1
    workers: int = 0
    steps_per_epoch: int | None = None  # default: the whole training set each epoch
    val_steps: int | None = None  # default: the whole validation set
    device: str | None = None
    seed: int = 0
    allow_download: bool = False
    progress: bool = True
    tensorboard: bool = True

    def to_json(self) -> dict:
        return {k: (str(v) if isinstance(v, Path) else list(v) if isinstance(v, tuple) else v)
                for k, v in asdict(self).items()}


@dataclass
class TrainResult:
    checkpoint: Path
    class_names: list[str]
    step_losses: list[float] = field(default_factory=list)
    epochs: list[dict] = field(default_factory=list)


def stages(config: TrainConfig) -> list[tuple[str, float]]:
    """(stage, learning rate) of each epoch: heads first, then all layers at a tenth."""
    return [("heads", config.lr)] * config.epochs_heads + [("all", config.lr / 10)] * config.epochs_all


def _model_config(config: TrainConfig, **overrides) -> MaskRCNNConfig:
    return MaskRCNNConfig(min_size=config.min_size, max_size=config.max_size, anchor_sizes=tuple(config.anchor_sizes),
                          box_batch_size_per_image=config.box_batch_size_per_image,
                          box_positive_fraction=config.box_positive_fraction, box_nms_thresh=config.box_nms_thresh,
                          rpn_pre_nms_top_n_train=config.rpn_pre_nms_top_n,
                          rpn_pre_nms_top_n_test=config.rpn_pre_nms_top_n,
                          rpn_post_nms_top_n_train=config.rpn_post_nms_top_n_train,
                          rpn_post_nms_top_n_test=config.rpn_post_nms_top_n_test, **overrides)


def _new_heads(model, n_classes: int) -> None:
    """Replace the box and mask predictors for ``n_classes`` (torchvision's fine-tuning recipe)."""
    box_in = model.roi_heads.box_predictor.cls_score.in_features
    model.roi_heads.box_predictor = FastRCNNPredictor(box_in, n_classes)
    mask_in = model.roi_heads.mask_predictor.conv5_mask.in_channels
    model.roi_heads.mask_predictor = MaskRCNNPredictor(mask_in, 256, n_classes)


def build_start(config: TrainConfig, class_names: list[str]):
    """Return (model, model config, first epoch, optimizer state or None) for the chosen start."""
    if config.start not in STARTS:
        raise TrainingError(f"unknown start {config.start!r}: one of {', '.join(STARTS)}")
    if config.start == "last":
        path = config.output / "last.pth"
        if not path.is_file():
            raise TrainingError(f"--start last: no checkpoint at {path}")
        state, names, model_config, data = read_checkpoint(path)
        if list(names) != class_names:
            raise TrainingError(f"{path} was trained for {list(names)}, the data has {class_names}")
        model = build_maskrcnn(names, model_config, trainable_backbone_layers=5)
        model.load_state_dict(state)
        return model, model_config, int(data.get("epoch", 0)), data.get("optimizer")
    if config.start == "coco":
        path = resolve_weights(COCO_START_WEIGHTS, config.weights, config.allow_download)
        state, names, source_config, _ = read_checkpoint(path)
        model_config = _model_config(config, batchnorm_eps=source_config.batchnorm_eps)
        model = build_maskrcnn(names, model_config, trainable_backbone_layers=5)
        model.load_state_dict(state)  # the anchors' sizes are not weights: the RPN's weights carry over
        if list(names) != class_names:
            _new_heads(model, len(class_names))
        return model, model_config, 0, None
    if config.start == "imagenet":
        path = resolve_weights(RESNET50_WEIGHTS, config.weights, config.allow_download)
        model_config = _model_config(config)
        model = build_maskrcnn(class_names, model_config, trainable_backbone_layers=5)
        state = {k: v for k, v in state_dict_in(read_weights_file(path)).items() if not k.startswith("fc.")}
        try:
            model.backbone.body.load_state_dict(state)
        except (RuntimeError, TypeError, AttributeError) as exc:
            raise CheckpointError(f"{path} is not a ResNet-50 state dict: {str(exc)[:300]}") from None
        return model, model_config, 0, None
    model_config = _model_config(config, frozen_batchnorm=False)
    return build_maskrcnn(class_names, model_config), model_config, 0, None


def _set_stage(model, stage: str) -> list[torch.nn.Parameter]:
    for name, param in model.named_parameters():
        param.requires_grad = stage == "all" or not name.startswith("backbone.body.")
    return [p for p in model.parameters() if p.requires_grad]


@torch.no_grad()
def validation_loss(model, loader, device, steps: int | None) -> float:
    """Mean loss over the validation set: losses need train mode, but BatchNorm keeps its statistics."""
    model.train()
    norms = [m for m in model.modules() if isinstance(m, torch.nn.BatchNorm2d)]
    for m in norms:
        m.eval()
    total, n = 0.0, 0
    for k, (images, targets) in enumerate(loader):
        if steps is not None and k >= steps:
            break
        losses = model([i.to(device) for i in images], [_to(t, device) for t in targets])
        total += float(sum(losses.values()))
        n += 1
    return total / max(n, 1)


def _to(target: dict, device) -> dict:
    return {k: v.to(device) if torch.is_tensor(v) else v for k, v in target.items()}


def _csv_writer(path: Path, columns: list[str]):
    new = not path.is_file()
    handle = path.open("a", newline="")
    writer = csv.writer(handle)
    if new:
        writer.writerow(columns)
    return handle, writer


def plot_losses(output: Path) -> Path:
    """``loss_curve.png`` from ``losses.csv`` (every step, and its running mean) and ``epochs.csv``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with (output / "losses.csv").open() as handle:
        steps = list(csv.DictReader(handle))
    epochs = []
    if (output / "epochs.csv").is_file():
        with (output / "epochs.csv").open() as handle:
            epochs = list(csv.DictReader(handle))
    fig, ax = plt.subplots(figsize=(7, 4), dpi=100)
    losses = [float(r["loss"]) for r in steps]
    ax.plot(range(1, len(losses) + 1), losses, color="#9ab", lw=0.8, label="training loss per step")
    if epochs:
        per_epoch = len(losses) / len(epochs)
        xs = [per_epoch * (k + 1) for k in range(len(epochs))]
        ax.plot(xs, [float(e["train_loss"]) for e in epochs], "o-", color="#d33", label="training, epoch mean")
        if any(e["val_loss"] for e in epochs):
            ax.plot(xs, [float(e["val_loss"]) if e["val_loss"] else math.nan for e in epochs], "o-", color="#36c",
                    label="validation")
    ax.set_xlabel("step")
    ax.set_ylabel("loss")
    ax.set_title("Mask R-CNN retraining")
    ax.legend()
    fig.tight_layout()
    path = output / "loss_curve.png"
    fig.savefig(path)
    plt.close(fig)
    return path


def _save(output: Path, epoch: int, model, names, model_config, optimizer, stage, config) -> Path:
    path = save_checkpoint(output / f"epoch_{epoch:03d}.pth", model, names, model_config,
                           optimizer=optimizer.state_dict(), epoch=epoch, stage=stage, train_config=config.to_json())
    with path.open("rb") as source, atomic_writer(output / "last.pth") as target:
        shutil.copyfileobj(source, target)
    return path


def train(config: TrainConfig) -> TrainResult:
    """Run (or resume) a training; raises TrainingError, CocoDataError, WeightsUnavailable, CheckpointError."""
    torch.manual_seed(config.seed)
    device = torch.device(config.device) if config.device else default_device()
    train_set = CocoInstances(config.train_images, config.train_annotations, config.max_instances, hflip=True)
    names = train_set.class_names
    val_set = None
    if config.val_images and config.val_annotations:
        val_set = CocoInstances(config.val_images, config.val_annotations, config.max_instances, class_names=names)
    model, model_config, first_epoch, optimizer_state = build_start(config, names)
    model.to(device)
    schedule = stages(config)
    if first_epoch >= len(schedule):
        raise TrainingError(f"{config.output / 'last.pth'} is at epoch {first_epoch}: nothing left of "
                            f"{len(schedule)} epochs (raise --epochs-all to train on)")
    config.output.mkdir(parents=True, exist_ok=True)
    loader = torch.utils.data.DataLoader(train_set, batch_size=config.batch_size, shuffle=True,
                                         num_workers=config.workers, collate_fn=collate,
                                         generator=torch.Generator().manual_seed(config.seed + first_epoch))
    val_loader = None if val_set is None else torch.utils.data.DataLoader(
        val_set, batch_size=1, shuffle=False, num_workers=config.workers, collate_fn=collate)
    steps_per_epoch = min(len(loader), config.steps_per_epoch or len(loader))
    writer = None
    if config.tensorboard:
        from torch.utils.tensorboard import SummaryWriter

        writer = SummaryWriter(log_dir=str(config.output / "tensorboard"), purge_step=first_epoch * steps_per_epoch)
    steps_handle, steps_csv = _csv_writer(config.output / "losses.csv",
                                          ["epoch", "stage", "step", "lr", "loss", *LOSS_KEYS])
    epochs_handle, epochs_csv = _csv_writer(config.output / "epochs.csv", ["epoch", "stage", "train_loss", "val_loss"])
    result = TrainResult(config.output / "last.pth", names)
    optimizer, current_stage = None, None
    try:
        for epoch in range(first_epoch, len(schedule)):
            stage, lr = schedule[epoch]
            if stage != current_stage:
                params = _set_stage(model, stage)
                optimizer = torch.optim.SGD(params, lr=lr, momentum=config.momentum, weight_decay=config.weight_decay)
                if optimizer_state is not None and epoch == first_epoch and schedule[epoch - 1][0] == stage:
                    optimizer.load_state_dict(optimizer_state)  # resumed inside the stage it stopped in
                current_stage = stage
            model.train()
            running = []
            bar = tqdm(loader, total=steps_per_epoch, desc=f"epoch {epoch + 1}/{len(schedule)} ({stage})",
                       unit="step", disable=not config.progress)
            for k, (images, targets) in enumerate(bar):
                if k >= steps_per_epoch:
                    break
                losses = model([i.to(device) for i in images], [_to(t, device) for t in targets])
                loss = sum(losses.values())
                if not torch.isfinite(loss):
                    raise TrainingError(f"the loss became {float(loss)} at epoch {epoch + 1}, step {k + 1}: "
                                        "lower --lr or check the annotations")
                optimizer.zero_grad(set_to_none=True)
                loss.backward()
                torch.nn.utils.clip_grad_norm_(params, config.clip)
                optimizer.step()
                value = loss.item()
                parts = {key: losses[key].item() for key in LOSS_KEYS}
                running.append(value)
                result.step_losses.append(value)
                step = epoch * steps_per_epoch + k
                steps_csv.writerow([epoch + 1, stage, step + 1, lr, f"{value:.6f}",
                                    *(f"{parts[key]:.6f}" for key in LOSS_KEYS)])
                if writer is not None:
                    writer.add_scalar("loss/train_step", value, step)
                    for key, part in parts.items():
                        writer.add_scalar(f"components/{key}", part, step)
                bar.set_postfix(loss=f"{sum(running[-20:]) / len(running[-20:]):.3f}")
            train_loss = sum(running) / max(len(running), 1)
            val_loss = validation_loss(model, val_loader, device, config.val_steps) if val_loader else None
            epochs_csv.writerow([epoch + 1, stage, f"{train_loss:.6f}", "" if val_loss is None else f"{val_loss:.6f}"])
            steps_handle.flush()
            epochs_handle.flush()
            if writer is not None:
                writer.add_scalar("loss/train_epoch", train_loss, epoch + 1)
                if val_loss is not None:
                    writer.add_scalar("loss/val_epoch", val_loss, epoch + 1)
            _save(config.output, epoch + 1, model, names, model_config, optimizer, stage, config)
            result.epochs.append({"epoch": epoch + 1, "stage": stage, "train_loss": train_loss, "val_loss": val_loss})
    finally:
        steps_handle.close()
        epochs_handle.close()
        if writer is not None:
            writer.close()
    plot_losses(config.output)
    return result


def _sizes(text: str) -> tuple[int, ...]:
    try:
        sizes = tuple(int(s) for s in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected five comma-separated sizes, got {text!r}") from None
    if len(sizes) != 5:
        raise argparse.ArgumentTypeError("expected five sizes, one per FPN level")
    return sizes


def build_parser() -> argparse.ArgumentParser:
    d = TrainConfig(Path(), Path(), Path())
    p = argparse.ArgumentParser(prog="python -m tools.detection.train", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--train-images", type=Path, required=True)
    p.add_argument("--train-annotations", type=Path, required=True, help="COCO instances JSON")
    p.add_argument("--val-images", type=Path)
    p.add_argument("--val-annotations", type=Path)
    p.add_argument("--output", type=Path, required=True, help="run folder: checkpoints, logs, curves")
    start = p.add_argument_group("start (default: the weights given, else from scratch)")
    start.add_argument("--coco-weights", type=Path, metavar="FILE",
                       help="start from this COCO Mask R-CNN (torchvision's file or a checkpoint), new heads")
    start.add_argument("--imagenet-weights", type=Path, metavar="FILE",
                       help="start from this ImageNet ResNet-50 state dict (torchvision's resnet50 file)")
    start.add_argument("--resume", action="store_true", help="go on from OUTPUT/last.pth")
    start.add_argument("--start", choices=STARTS, help="name the start instead; coco and imagenet without a file "
                       "look in LATTE_MASKRCNN_WEIGHTS / LATTE_RESNET50_WEIGHTS, then torchvision's cache")
    p.add_argument("--offline", action="store_true", help="never let torchvision download weights")
    for name, kind, help_ in (
        ("epochs-heads", int, "epochs of stage 1, heads only"), ("epochs-all", int, "epochs of stage 2, all layers"),
        ("lr", float, "learning rate of stage 1 (stage 2: a tenth)"), ("momentum", float, "SGD momentum"),
        ("weight-decay", float, "SGD weight decay"), ("clip", float, "gradient norm clip"),
        ("min-size", int, "images resized so the short side is this..."), ("max-size", int, "...and the long "
                                                                            "side at most this"),
        ("box-batch-size-per-image", int, "RoIs sampled per image for the heads"),
        ("box-positive-fraction", float, "share of positive RoIs among them"),
        ("box-nms-thresh", float, "NMS IoU of the final detections"),
        ("rpn-pre-nms-top-n", int, "RPN proposals kept before NMS"),
        ("rpn-post-nms-top-n-train", int, "RPN proposals kept after NMS in training"),
        ("rpn-post-nms-top-n-test", int, "...and in inference"), ("max-instances", int,
                                                                          "at most this many instances per image"),
        ("batch-size", int, "images per step"), ("workers", int, "data loader processes"),
        ("steps-per-epoch", int, "cap on steps per epoch (default: the whole set)"),
        ("val-steps", int, "cap on validation images (default: all)"), ("seed", int, "random seed")):
        default = getattr(d, name.replace("-", "_"))
        p.add_argument(f"--{name}", type=kind, default=default, help=f"{help_} (default: {default})")
    p.add_argument("--anchor-sizes", type=_sizes, default=d.anchor_sizes, metavar="S1,...,S5",
                   help="anchor size per FPN level (default: 8,16,32,64,128)")
    p.add_argument("--device", help="cpu, cuda or cuda:N (default: CUDA when there is one)")
    p.add_argument("--no-tensorboard", action="store_true")
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    chosen = [name for name, given in (("coco", args.coco_weights), ("imagenet", args.imagenet_weights),
                                       ("last", args.resume)) if given]
    if len(chosen) > 1 or (chosen and args.start and args.start != chosen[0]):
        parser.error(f"one start at a time: {', '.join(chosen + ([args.start] if args.start else []))}")
    start = chosen[0] if chosen else args.start or "scratch"
    skip = ("offline", "no_tensorboard", "coco_weights", "imagenet_weights", "resume", "start")
    values = {k: v for k, v in vars(args).items() if k not in skip}
    config = TrainConfig(**values, start=start, weights=args.coco_weights or args.imagenet_weights,
                         allow_download=not args.offline, tensorboard=not args.no_tensorboard)
    try:
        result = train(config)
    except (TrainingError, CocoDataError, WeightsUnavailable, CheckpointError) as exc:
        print(f"train: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"\ninterrupted: the last finished epoch is in {config.output / 'last.pth'}; "
              "--start last resumes there", file=sys.stderr)
        return 130
    last = result.epochs[-1]
    print(f"classes {result.class_names[1:]}; epoch {last['epoch']}: training loss {last['train_loss']:.3f}"
          + (f", validation {last['val_loss']:.3f}" if last["val_loss"] is not None else ""))
    print(f"checkpoint {result.checkpoint} (latte serve --maskrcnn-weights {result.checkpoint})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
