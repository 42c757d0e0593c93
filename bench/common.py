"""Shared helpers for the benchmarks: where the real data is, timing medians, and the results file.

Every bench writes what it printed, and the figures it names with :func:`figure`, to
``bench/results/<bench>.json`` (git-ignored) when it ends, with the commit and the date, so
figures are compared between runs, not copied by hand.
"""

from __future__ import annotations

import atexit
import datetime
import io
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
KITTI_DATA = Path(os.environ.get("LATTE_KITTI_DATA", REPO.parent / "shared" / "data"))
RESULTS = REPO / "bench" / "results"


class _Record(io.TextIOBase):
    """Standard output as it was, and a copy of what the running bench printed."""

    def __init__(self, out):
        self.out = out
        self.bench: str | None = None
        self.printed: dict[str, list[str]] = {}
        self.figures: dict[str, dict] = {}

    def write(self, text: str) -> int:
        if self.bench is not None:
            self.printed[self.bench].append(text)
        return self.out.write(text)

    def flush(self) -> None:
        self.out.flush()

    def fileno(self) -> int:
        return self.out.fileno()

    def isatty(self) -> bool:
        return self.out.isatty()

    @property
    def encoding(self) -> str:
        return self.out.encoding

    def start(self, bench: str) -> None:
        self.bench = bench
        self.printed.setdefault(bench, [])
        self.figures.setdefault(bench, {})

    def save(self) -> None:
        if {"-h", "--help"} & set(sys.argv[1:]):
            return  # a bench's help is no result of it
        try:
            commit = subprocess.run(["git", "-C", str(REPO), "describe", "--always", "--dirty"], capture_output=True,
                                    text=True, timeout=10).stdout.strip() or None
        except (OSError, subprocess.SubprocessError):
            commit = None
        RESULTS.mkdir(exist_ok=True)
        for bench, lines in self.printed.items():
            doc = {"bench": bench, "commit": commit, "date": datetime.datetime.now().isoformat(timespec="seconds"),
                   "figures": self.figures[bench], "printed": "".join(lines).splitlines()}
            tmp = RESULTS / f".{bench}.json.tmp"
            tmp.write_text(json.dumps(doc, indent=1))
            tmp.replace(RESULTS / f"{bench}.json")


_RECORD = _Record(sys.stdout)
sys.stdout = _RECORD
atexit.register(_RECORD.save)


def start(bench: str) -> None:
    """Record what follows as the bench ``bench`` (its file's stem); run_all calls it for each."""
    _RECORD.start(bench)


def figure(name: str, value, unit: str | None = None, target=None) -> None:
    """Name a figure of the running bench for its results file (``unit``, ``target`` as printed)."""
    if _RECORD.bench is not None:
        _RECORD.figures[_RECORD.bench][name] = {"value": value, "unit": unit, "target": target}


if Path(sys.argv[0]).parent.resolve() == Path(__file__).parent and Path(sys.argv[0]).stem != "run_all":
    start(Path(sys.argv[0]).stem)


def median_ms(fn, repeat: int = 30, warmup: int = 3) -> float:
    """Return the median wall time of ``fn()`` in milliseconds."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times) * 1000


def real_frames():
    """Yield (sequence, frame ref) of the real KITTI frames, or nothing when absent."""
    from latte.dataset import Dataset

    if not KITTI_DATA.is_dir():
        print(f"(real KITTI data not found at {KITTI_DATA}; set LATTE_KITTI_DATA)")
        return
    for seq in Dataset.discover(KITTI_DATA).sequences.values():
        for ref in seq.frames:
            yield seq, ref


# The Argoverse sweeps' labels in the KITTI layout give the box's centre where KITTI gives its bottom:
# their boxes float half their height over their points (car boxes from 0.2-0.6 m up while their points'
# lowest 2 % lie at -0.4 to -0.7 m; effort_real prints the lift), so the benches lower them by half
# their height.  Bird's-eye figures do not change; 3D ones and which labels hold enough points do.
CENTRE_AS_BOTTOM = frozenset({"argoverse-training"})


def label_box(seq_id: str, obj, calib):
    """The LiDAR-frame box of label ``obj`` of a frame of recording ``seq_id`` (see ``CENTRE_AS_BOTTOM``)."""
    from latte.geometry import Box3D
    from latte.labels.kitti import object_to_box

    box = object_to_box(obj, calib)
    if seq_id in CENTRE_AS_BOTTOM:
        box = Box3D((box.center[0], box.center[1], box.center[2] - box.size[2] / 2), box.size, box.yaw)
    return box


def labelled_frames(limit: int | None = None):
    """Yield (sequence, frame ref) of the real frames that have KITTI label files, the first ``limit``
    of them (all: None), with a progress bar on stderr where there are many (KITTI's whole object
    training set under ``LATTE_KITTI_DATA`` is 7481 frames)."""
    from tqdm import tqdm

    frames = [(seq, ref) for seq, ref in real_frames() if ref.label is not None]
    frames = frames[:limit] if limit is not None else frames
    yield from tqdm(frames, desc="labelled frames", unit="frame", disable=len(frames) < 50, file=sys.stderr)


def frames_argument(parser) -> None:
    """Add ``--frames N`` (the first N labelled real frames; all by default) to a bench's parser."""
    parser.add_argument("--frames", type=int, default=None, metavar="N",
                        help="measure on the first N labelled real frames only (default: all; the project's data "
                             "has 8, KITTI's object training set 7481: set LATTE_KITTI_DATA to it)")
