"""Commands on saved labels: ``latte export``, ``latte import``, ``latte history``, and the demo data."""

from __future__ import annotations

import argparse
from pathlib import Path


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


def _progress(bar):
    """A progress callback ``(done, total)`` moving ``bar`` one frame on."""
    def step(done: int, total: int) -> None:
        bar.total = total
        bar.update(1)

    return step


def cmd_export(data: Path, annotations: Path, fmt: str, out: Path, sequences: list[str] | None,
            verified_only: bool = False, with_scans: bool = False) -> int:
    from latte.atomic import atomic_write
    from latte.dataset import Dataset
    from latte.exchange import export_sequence
    from latte.store import AnnotationStore

    dataset = Dataset.discover(data)
    store = AnnotationStore(annotations)
    wanted = sequences or list(dataset.sequences)
    written = 0
    for seq_id in wanted:
        if fmt == "semantickitti":  # a frame's scan is read for it: written as it goes, resumable
            from tqdm import tqdm

            from latte.exchange.resume import ResumableFiles

            sink = ResumableFiles(out / seq_id, fmt, with_scans)
            bar = tqdm(total=len(dataset.sequence(seq_id).frames), desc=seq_id, unit="frame", leave=False)
            result = export_sequence(dataset, store, seq_id, fmt, verified_only, with_scans,
                                     progress=_progress(bar), files=sink, skip=sink.done)
            bar.close()
            written += sink.written
            if sink.skipped:
                print(f"  {sink.skipped} frame(s) skipped: written before at the same revision (the export resumes; "
                      f"remove {sink.manifest.name} to write them again)")
        else:
            result = export_sequence(dataset, store, seq_id, fmt, verified_only, with_scans)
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


def cmd_import(data: Path, annotations: Path, fmt: str, sequence: str, labels: Path | None, force: bool) -> int:
    from latte.dataset import Dataset
    from latte.exchange import import_sequence
    from latte.store import AnnotationStore

    result = import_sequence(Dataset.discover(data), AnnotationStore(annotations), sequence, fmt, labels, force)
    for note in result.notes:
        print(f"  {note}")
    print(f"{sequence}: imported {len(result.imported)} frame(s) into {annotations.resolve()}")
    return 0


def cmd_history(args: argparse.Namespace) -> int:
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


def cmd_settings(args: argparse.Namespace) -> int:
    """Print the public settings in force as TOML, each changed one with the file that set it."""
    from latte.settings import load_settings

    settings = load_settings(args.config)
    if args.sequence is not None:
        if args.data is None:
            raise ValueError("--sequence needs --data: the recordings holding it")
        from latte.dataset import Dataset

        settings = settings.for_recording(Dataset.discover(args.data).sequence(args.sequence).root)
    elif args.data is not None:
        raise ValueError("--data needs --sequence: the recording whose own latte.toml to read")
    print(f"# latte's public settings; read from: {', '.join(settings.sources) or 'the defaults only'}")
    for group, values in settings.public().items():
        print(f"\n[{group}]")
        for key, value in values.items():
            source = settings.changed.get(f"{group}.{key}")
            print(f"{key} = {_toml(value)}{f'  # from {source}' if source else ''}")
    return 0


def _toml(value) -> str:
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {_toml(v)}" for k, v in value.items()) + " }"
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value)
