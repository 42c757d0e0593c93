"""Pre-labelling on a Ray cluster (Ray Data): ``latte prelabel --ray local|auto|ADDRESS``.

The driver lists the frames still to do (those without an ``instances/<frame>.json``, or all
with ``--overwrite``), hands them to a Ray Data pipeline whose workers each load Mask R-CNN
once (an actor class under ``map_batches``) and send back each frame's COCO document, and
writes every file atomically as it arrives, exactly as the single-process run does: a run
interrupted on the cluster resumes like a local one.  The workers read the images by path:
on a cluster the data must lie on a filesystem every node sees.

``local`` starts Ray inside the command with this machine's cores; ``auto`` joins the
cluster that ``ray start --head`` started on this machine, ``HOST:PORT`` (or ``ray://...``)
one elsewhere.  Ray is an optional dependency: ``pip install 'latte[cluster]'``.
"""

from __future__ import annotations

import json
import os
import socket
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path

from tqdm import tqdm

from latte.dataset import Dataset
from latte.prelabel import PrelabelResult
from latte.segmentation.coco import write_document
from latte.segmentation.precomputed import instances_path


class ClusterError(RuntimeError):
    """Ray is missing, or the cluster cannot be reached; the message says what to do."""


def _check_reachable(address: str, timeout: float = 3.0) -> None:
    """Fail at once for a HOST:PORT nobody listens on (Ray itself would wait a long while)."""
    target = address.removeprefix("ray://")
    host, sep, port = target.rpartition(":")
    if not sep or not port.isdigit():
        raise ClusterError(f"--ray {address!r}: give local, auto, HOST:PORT or ray://HOST:PORT")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=timeout):
            pass
    except OSError as exc:
        raise ClusterError(f"no Ray cluster answers at {address} ({exc.strerror or exc}): start one with "
                           "`ray start --head` there, or use --ray local") from None


def start_ray(address: str, workers: int):
    """``ray.init`` for ``local`` (this machine's cores), ``auto`` or an address; returns the module."""
    try:
        import ray
    except ImportError:
        raise ClusterError("Ray is not installed: pip install 'latte[cluster]' (or: pip install 'ray[data]')") from None
    quiet = {"include_dashboard": False, "log_to_driver": False, "configure_logging": False}
    try:
        if address == "local":
            ray.init(num_cpus=max(os.cpu_count() or 1, workers), **quiet)
        else:
            if address != "auto":
                _check_reachable(address)
            ray.init(address=address, **quiet)
    except ClusterError:
        raise
    except (ConnectionError, RuntimeError, ValueError) as exc:
        raise ClusterError(f"cannot join the Ray cluster at {address}: {str(exc)[:300]}") from None
    ray.data.DataContext.get_current().enable_progress_bars = False  # the driver shows its own
    return ray


class _Segment:
    """One worker: Mask R-CNN loaded once, each frame's image segmented into its COCO document."""

    def __init__(self, weights: str | None, min_score: float, device: str | None, threads: int):
        import torch

        from latte.segmentation.maskrcnn import load_maskrcnn

        torch.set_num_threads(max(1, threads))
        self.segmenter = load_maskrcnn(weights, min_score, device)

    def __call__(self, batch: dict) -> dict:
        from latte.dataset import load_image
        from latte.segmentation.coco import instances_to_coco

        docs = []
        for frame, image, name in zip(batch["frame"], batch["image"], batch["name"], strict=True):
            try:
                pixels = load_image(Path(image))
            except OSError as exc:
                docs.append(json.dumps({"error": f"unreadable image {image}: {exc}"}))
                continue
            instances = self.segmenter.segment(pixels)
            info = {"description": f"instance masks of frame {frame} by {self.segmenter.tag}",
                    "date_created": datetime.now(UTC).isoformat(timespec="seconds")}
            docs.append(json.dumps(instances_to_coco(instances, (pixels.shape[1], pixels.shape[0]), name, info)))
        return {"sequence": batch["sequence"], "frame": batch["frame"], "doc": docs}


def ray_prelabel(dataset: Dataset, sequence_ids: list[str], weights: str | Path | None, min_score: float,
                 device: str | None, address: str = "local", workers: int = 2, gpus_per_worker: float = 0.0,
                 overwrite: bool = False, progress: bool = True,
                 on_frame: Callable[[str, str], None] | None = None) -> dict[str, PrelabelResult]:
    """Segment the sequences' frames on Ray; returns each sequence's result, as ``prelabel_sequence`` does."""
    results = {s: PrelabelResult() for s in sequence_ids}
    items = []
    for seq_id in sequence_ids:
        seq = dataset.sequence(seq_id)
        for ref in seq.frames:
            if ref.image is None or not ref.image.is_file():
                results[seq_id].no_image.append(ref.frame_id)
            elif instances_path(seq.root, ref.frame_id).is_file() and not overwrite:
                results[seq_id].skipped.append(ref.frame_id)
            else:
                items.append({"sequence": seq_id, "frame": ref.frame_id, "image": str(ref.image.resolve()),
                              "name": ref.image.name})
    if not items:
        return results
    ray = start_ray(address, workers)
    try:
        cpus = max(1, (os.cpu_count() or 1) // workers) if address == "local" else 1
        resources = {"num_gpus": gpus_per_worker} if gpus_per_worker > 0 else {"num_cpus": cpus}
        pipeline = ray.data.from_items(items).map_batches(
            _Segment, fn_constructor_kwargs={"weights": None if weights is None else str(weights),
                                             "min_score": min_score, "device": device, "threads": cpus},
            batch_size=1, concurrency=workers, **resources)
        bar = tqdm(total=len(items), desc="prelabel on Ray", unit="frame", disable=not progress)
        for row in pipeline.iter_rows():
            seq = dataset.sequence(row["sequence"])
            result = results[seq.id]
            doc = json.loads(row["doc"])
            if "error" in doc:
                result.failed.append((row["frame"], doc["error"]))
            else:
                write_document(instances_path(seq.root, row["frame"]), row["doc"])
                result.written.append(row["frame"])
                result.instances += len(doc.get("annotations", []))
                if on_frame is not None:
                    on_frame(seq.id, row["frame"])
            bar.update(1)
        bar.close()
    finally:
        ray.shutdown()
        _close_ray_log_files()
    return results


def _close_ray_log_files() -> None:
    """Ray Data logs to files of its session through handlers it leaves open after shutdown; closed,
    they open a file again on their next record (the next run's session)."""
    import logging

    for name, logger in list(logging.Logger.manager.loggerDict.items()):
        if not name.startswith("ray") or not isinstance(logger, logging.Logger):
            continue
        for handler in list(logger.handlers):
            if isinstance(handler, logging.FileHandler) or type(handler).__name__ == "SessionFileHandler":
                handler.close()
