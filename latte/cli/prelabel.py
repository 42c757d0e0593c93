"""``latte prelabel`` (masks, and with ``--boxes`` proposals, here or on Ray) and ``latte weights``."""

from __future__ import annotations

import argparse
import sys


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


def _propose(dataset, store, wanted: list[str], config=None) -> int:
    from latte.prelabel import propose_sequence
    from latte.settings import load_settings

    settings = load_settings(config)
    return _each_sequence(wanted, lambda seq_id: propose_sequence(dataset, store, seq_id, settings=settings),
                          _propose_summary)


def cmd_prelabel(args: argparse.Namespace) -> int:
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
        return _propose(dataset, AnnotationStore(args.annotations), wanted, args.config)
    print(f"Mask R-CNN {segmenter.tag} on {segmenter.device}, minimum score {segmenter.min_score:g}")
    code = _each_sequence(wanted, lambda seq_id: prelabel_sequence(
        dataset, seq_id, segmenter, overwrite=args.overwrite, describe=segmenter.tag), _summary)
    if code == 130 or not args.boxes:
        return code
    return max(code, _propose(dataset, AnnotationStore(args.annotations), wanted, args.config))


def _summary(r) -> str:
    return (f"{len(r.written)} frame(s) segmented ({r.instances} instances), {len(r.skipped)} already done, "
            f"{len(r.no_image)} without an image, {len(r.failed)} failed")


def _prelabel_on_ray(args: argparse.Namespace, dataset, wanted: list[str]) -> int:
    from latte.ray_prelabel import ClusterError, ray_prelabel
    from latte.segmentation.weights import MASKRCNN_WEIGHTS, WeightsUnavailable, resolve_weights
    from latte.settings import load_settings
    from latte.store import AnnotationStore

    try:
        weights = resolve_weights(MASKRCNN_WEIGHTS, args.maskrcnn_weights)  # fails here, not on every worker
    except WeightsUnavailable as exc:
        print(f"latte prelabel: {exc}", file=sys.stderr)
        return 2
    print(f"Mask R-CNN {weights.name} on Ray ({args.ray}): {args.workers} worker(s)"
          + (f", {args.gpus_per_worker:g} GPU each" if args.gpus_per_worker else ", CPU"))
    settings = load_settings(args.config)
    try:
        results = ray_prelabel(dataset, wanted, weights, args.min_score, args.device, args.ray, args.workers,
                               args.gpus_per_worker, args.overwrite,
                               store=AnnotationStore(args.annotations) if args.boxes else None, settings=settings)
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


def cmd_weights(args: argparse.Namespace) -> int:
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
