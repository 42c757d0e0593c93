"""Pre-labelling on a Ray cluster (Ray Data): ``latte prelabel --ray local|auto|ADDRESS``.

The driver lists the frames still to do (those without an ``instances/<frame>.json``, or all
with ``--overwrite``), hands them to a Ray Data pipeline whose workers each load Mask R-CNN
once (an actor class under ``map_batches``) and send back each frame's COCO document, and
writes every file atomically as it arrives, exactly as the single-process run does: a run
interrupted on the cluster resumes like a local one.  With ``--boxes`` the workers also propose
each unannotated frame's boxes (from its points and the masks they just made) and the driver
saves them as the frame's first revision, as ``latte prelabel --boxes`` does in one process.
The workers read the images and scans by path: on a cluster the data must lie on a filesystem
every node sees.

``local`` starts Ray inside the command with this machine's cores; ``auto`` joins the
cluster that ``ray start --head`` started on this machine, ``HOST:PORT`` (or ``ray://...``)
one elsewhere.  Ray is an optional dependency: ``pip install 'latte[cluster]'``.
"""

from __future__ import annotations

import json
import os
import socket
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

from tqdm import tqdm

from latte.annotation import BoxAnnotation
from latte.dataset import Dataset, FrameRef
from latte.prelabel import PrelabelResult, ProposeResult, record_proposals
from latte.segmentation.coco import write_document
from latte.segmentation.precomputed import instances_path
from latte.settings import Settings
from latte.store import AnnotationStore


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


def _frame_item(seq, ref, segment: bool, propose: bool, settings: str = "") -> dict:
    """What a worker needs of one frame, in plain strings (Ray Data carries rows as Arrow tables);
    ``settings``: the recording's public settings as JSON (``Settings.public``), "" for the defaults."""
    return {"sequence": seq.id, "root": str(seq.root.resolve()), "frame": ref.frame_id, "index": ref.index,
            "settings": settings,
            "image": str(ref.image.resolve()) if ref.image is not None else "",
            "name": ref.image.name if ref.image is not None else "", "velodyne": str(ref.velodyne.resolve()),
            "calib": [str(p.resolve()) for p in ref.calib], "calib_format": ref.calib_format,
            "segment": segment, "propose": propose}


def _frame_ref(item) -> FrameRef:
    return FrameRef(sequence_id=item["sequence"], frame_id=item["frame"], index=int(item["index"]),
                    velodyne=Path(item["velodyne"]), image=Path(item["image"]) if item["image"] else None,
                    calib=tuple(Path(p) for p in item["calib"]), calib_format=item["calib_format"])


class _Segment:
    """One worker: Mask R-CNN loaded once; each frame's image segmented into its COCO document and,
    where asked, the frame's whole-frame proposals made from its points and those masks."""

    def __init__(self, weights: str | None, min_score: float, device: str | None, threads: int):
        import torch

        from latte.segmentation.maskrcnn import load_maskrcnn

        torch.set_num_threads(max(1, threads))
        self.segmenter = load_maskrcnn(weights, min_score, device)

    def _document(self, item) -> tuple[dict, object]:
        """The frame's COCO document (or ``{"error": ...}``) and its image (None where unreadable)."""
        from latte.dataset import load_image
        from latte.segmentation.coco import instances_to_coco

        try:
            pixels = load_image(Path(item["image"]))
        except OSError as exc:
            return {"error": f"unreadable image {item['image']}: {exc}"}, None
        instances = self.segmenter.segment(pixels)
        info = {"description": f"instance masks of frame {item['frame']} by {self.segmenter.tag}",
                "date_created": datetime.now(UTC).isoformat(timespec="seconds")}
        return instances_to_coco(instances, (pixels.shape[1], pixels.shape[0]), item["name"], info), pixels

    @staticmethod
    def _proposals(item, document: dict | None, image) -> dict:
        from latte.dataset import DatasetError
        from latte.frame import read_frame
        from latte.prelabel import frame_proposals, masks_fusion
        from latte.settings import Settings

        ref = _frame_ref(item)
        settings = Settings().with_values(json.loads(item["settings"]), "the driver") if item["settings"] \
            else Settings()
        try:
            frame = read_frame(ref.velodyne, settings.ground, settings.oneclick)
        except DatasetError as exc:
            return {"error": str(exc)}
        fusion = masks_fusion(frame, ref, Path(item["root"]), document, image)
        return {"boxes": [b.to_json() for b in frame_proposals(frame, fusion, settings)],
                "with_masks": fusion is not None}

    def __call__(self, batch: dict) -> dict:
        docs, proposals = [], []
        for item in ({k: batch[k][i] for k in batch} for i in range(len(batch["frame"]))):
            doc, image = self._document(item) if item["segment"] else (None, None)
            docs.append(json.dumps(doc) if doc is not None else "")
            usable = doc if image is not None else None  # a document, not an error
            proposals.append(json.dumps(self._proposals(item, usable, image)) if item["propose"] else "")
        return {"sequence": batch["sequence"], "frame": batch["frame"], "doc": docs, "proposals": proposals}


@dataclass
class RayResults:
    """What a Ray run did, per sequence: the segmentation (as ``prelabel_sequence`` reports it) and,
    with ``boxes``, the proposals (as ``propose_sequence`` reports them)."""

    segmented: dict[str, PrelabelResult]
    proposed: dict[str, ProposeResult] | None = None


def ray_prelabel(dataset: Dataset, sequence_ids: list[str], weights: str | Path | None, min_score: float,
                 device: str | None, address: str = "local", workers: int = 2, gpus_per_worker: float = 0.0,
                 overwrite: bool = False, progress: bool = True, store: AnnotationStore | None = None,
                 settings: Settings | None = None) -> RayResults:
    """Segment the sequences' frames on Ray; with a ``store``, the workers also propose boxes for the
    frames nobody annotated yet, which the driver saves as their first revision (``latte prelabel
    --boxes``: saved work is never touched), with ``settings`` (each recording's own ``latte.toml``
    over them)."""
    results = RayResults({s: PrelabelResult() for s in sequence_ids},
                         {s: ProposeResult() for s in sequence_ids} if store is not None else None)
    items = []
    for seq_id in sequence_ids:
        seq = dataset.sequence(seq_id)
        own = json.dumps((settings or Settings()).for_recording(seq.root).public()) if store is not None else ""
        for ref in seq.frames:
            segment = False
            if ref.image is None or not ref.image.is_file():
                results.segmented[seq_id].no_image.append(ref.frame_id)
            elif instances_path(seq.root, ref.frame_id).is_file() and not overwrite:
                results.segmented[seq_id].skipped.append(ref.frame_id)
            else:
                segment = True
            propose = False
            if store is not None:
                if store.load(seq.id, ref.frame_id).revision > 0:
                    results.proposed[seq_id].saved_before.append(ref.frame_id)
                else:
                    propose = True
            if segment or propose:
                items.append(_frame_item(seq, ref, segment, propose, own))
    if not items:
        return results
    ray = start_ray(address, workers)
    try:
        cpus = max(1, (os.cpu_count() or 1) // workers) if address == "local" else 1
        resources = {"num_gpus": gpus_per_worker} if gpus_per_worker > 0 else {"num_cpus": cpus}
        ray.data.DataContext.get_current().execution_options.preserve_order = True  # track ids in frame order
        pipeline = ray.data.from_items(items).map_batches(
            _Segment, fn_constructor_kwargs={"weights": None if weights is None else str(weights),
                                             "min_score": min_score, "device": device, "threads": cpus},
            batch_size=1, concurrency=workers, **resources)
        bar = tqdm(total=len(items), desc="prelabel on Ray", unit="frame", disable=not progress)
        for row in pipeline.iter_rows():
            seq = dataset.sequence(row["sequence"])
            if row["doc"]:
                _take_document(results.segmented[seq.id], seq, row["frame"], row["doc"])
            if row["proposals"]:
                _take_proposals(results.proposed[seq.id], store, seq, row["frame"], json.loads(row["proposals"]))
            bar.update(1)
        bar.close()
    finally:
        ray.shutdown()
        _close_ray_log_files()
    return results


def _take_document(result: PrelabelResult, seq, frame_id: str, text: str) -> None:
    doc = json.loads(text)
    if "error" in doc:
        result.failed.append((frame_id, doc["error"]))
        return
    write_document(instances_path(seq.root, frame_id), text)
    result.written.append(frame_id)
    result.instances += len(doc.get("annotations", []))


def _take_proposals(result: ProposeResult, store: AnnotationStore, seq, frame_id: str, answer: dict) -> None:
    if "error" in answer:
        result.failed.append((frame_id, answer["error"]))
        return
    record_proposals(result, store, seq, frame_id, [BoxAnnotation.from_json(b) for b in answer["boxes"]],
                     bool(answer["with_masks"]))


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
