"""The annotation store: one JSON file per frame, atomic writes, revisions, history.

Layout under the annotations folder (never inside the data folder, so read-only
datasets work)::

    <sequence id>/<frame id>.json            {sequence, frame, revision, boxes, dontcare, deleted}
    <sequence id>/history/<frame id>.jsonl   every saved revision, appended
    <sequence id>/labels/<frame id>/<r>.npz  the points labelled by hand at revision r (compressed;
                                             a later revision that keeps them names r)
    <sequence id>/tracks.json                {next}: the sequence's next unused track id
    <sequence id>/revisions.log              "<frame> <revision>" per save, appended: the saved
                                             revisions without reading every frame file

A save names the revision it edits; when that is not the current one the save
fails with :class:`ConflictError` and writes nothing.  Writes go to a temporary
file that is fsynced and renamed over the old one, so a crash mid-save leaves the
previous revision intact.  A file that does not parse is reported, never
silently overwritten.

The frame file is the truth: it carries its revision whole (boxes, who saved it, when), and
the history line is appended after it.  A crash between the two leaves the history one
revision short, never ahead; the next save appends the missing line from the frame file
first, and reading the history adds it too.  A torn history line (a crash mid-append) is
cut off before the next append and skipped when read.  Histories written by older versions,
which appended first, may name a revision the frame never reached: reading leaves such
revisions out and keeps the last line of a revision written twice.
"""

from __future__ import annotations

import json
import os
import re
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

from latte.annotation import BoxAnnotation, ValidationError, check_user, merge_boxes, parse_boxes, parse_regions
from latte.atomic import atomic_write
from latte.deleted import remember
from latte.history_log import last_revision, records_by_revision
from latte.point_labels import PaintedLabels, read_painted, write_painted

_SAFE = re.compile(r"^[A-Za-z0-9_.-]+$")
__all__ = ["AnnotationStore", "ConflictError", "CorruptAnnotationError", "FrameAnnotation", "StoreError",
           "UnknownRevisionError", "merge_boxes"]


class StoreError(RuntimeError):
    """The store cannot do what was asked."""


class UnknownRevisionError(KeyError):
    """A revision a frame never had."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else "unknown revision"


class ConflictError(StoreError):
    """A save named a revision that is no longer the current one."""

    def __init__(self, sequence: str, frame: str, given: int, current: int):
        super().__init__(
            f"{sequence}/{frame} is at revision {current}, but the save edits revision {given}: "
            "someone saved in between; reload to see their changes"
        )
        self.current = current


class CorruptAnnotationError(StoreError):
    """An annotation file on disk does not parse; it is left untouched."""


@dataclass(frozen=True)
class FrameAnnotation:
    """A frame's saved boxes at one revision (0: nothing saved yet).

    ``dontcare`` holds KITTI's DontCare image regions ``(left, top, right, bottom)``
    in pixels: areas whose objects nobody labelled, kept so exports keep them.
    """

    sequence: str
    frame: str
    revision: int
    boxes: tuple[BoxAnnotation, ...]
    dontcare: tuple[tuple[float, float, float, float], ...] = ()
    deleted: tuple[BoxAnnotation, ...] = ()  # boxes deleted from the frame, remembered (latte.deleted)
    painted: int = 0  # the revision whose labels file holds this one's hand-painted point labels (0: none)

    def to_json(self) -> dict:
        return {
            "sequence": self.sequence,
            "frame": self.frame,
            "revision": self.revision,
            "boxes": [b.to_json() for b in self.boxes],
            "dontcare": [list(r) for r in self.dontcare],
            "deleted": [b.to_json() for b in self.deleted],
            "painted": self.painted,
        }


def _painted_revision(record: dict, revision: int) -> int | None:
    """A saved record's ``painted`` (its labels file's revision, 0: none); None for no revision <= ``revision``."""
    painted = record.get("painted", 0)
    fits = isinstance(painted, int) and not isinstance(painted, bool) and 0 <= painted <= revision
    return painted if fits else None


def _check_id(value: str, what: str) -> str:
    if not isinstance(value, str) or not _SAFE.match(value) or value in (".", ".."):
        raise StoreError(f"{what} id {value!r} is not a safe name")
    return value


class AnnotationStore:
    """Reads and writes frame annotations under ``root``; safe across threads of one process."""

    # A test's hook: called with the name of each step of a save ("validated", "frame_written",
    # "history_appended", "logged"), so that a crash can be made to happen at any of them.
    fault: Callable[[str], None] | None = None

    def __init__(self, root: Path | str):
        self.root = Path(root)
        self._lock = threading.Lock()
        self._revisions: dict[str, dict[str, int]] = {}  # sequence -> {frame: revision}, as the log says
        self._log_lines: dict[str, int] = {}  # lines in each sequence's log: rewritten whole when mostly stale
        self._track_ids: dict[str, tuple[int, int]] = {}  # sequence -> (next id, end of the block on disk)
        self.saves = 0  # revisions written by this store: readers of every frame look again when it moves

    def _path(self, sequence: str, frame: str) -> Path:
        return self.root / _check_id(sequence, "sequence") / f"{_check_id(frame, 'frame')}.json"

    def _history_path(self, sequence: str, frame: str) -> Path:
        return self.root / sequence / "history" / f"{frame}.jsonl"

    def _read(self, sequence: str, frame: str) -> FrameAnnotation:
        return self._read_record(sequence, frame)[0]

    def _read_record(self, sequence: str, frame: str) -> tuple[FrameAnnotation, dict | None]:
        """The frame's annotation and its file's whole record (None before the first save)."""
        path = self._path(sequence, frame)
        try:
            raw = path.read_bytes()
        except FileNotFoundError:
            return FrameAnnotation(sequence, frame, 0, ()), None
        except OSError as exc:
            raise StoreError(f"cannot read {path}: {exc.strerror}") from exc
        try:
            data = json.loads(raw)
            if not isinstance(data, dict) or not isinstance(data.get("revision"), int):
                raise ValidationError("no integer 'revision'")
            if data.get("sequence") != sequence or data.get("frame") != frame:
                raise ValidationError(f"it names {data.get('sequence')}/{data.get('frame')}")
            boxes = parse_boxes(data.get("boxes"))
            dontcare = parse_regions(data.get("dontcare", []))
            deleted = parse_boxes(data.get("deleted", []))
            painted = _painted_revision(data, data["revision"])
            if painted is None:
                raise ValidationError(f"'painted' must be a revision up to this one, got {data.get('painted')!r:.40}")
        except (ValueError, ValidationError) as exc:
            raise CorruptAnnotationError(
                f"annotation file {path} is corrupt ({exc}); it was left untouched: "
                "restore it from its history file or move it away"
            ) from None
        return FrameAnnotation(sequence, frame, data["revision"], tuple(boxes), tuple(dontcare), tuple(deleted),
                               painted), data

    def load(self, sequence: str, frame: str) -> FrameAnnotation:
        """Return the frame's current annotation (revision 0 and no boxes when none is saved)."""
        with self._lock:
            return self._read(sequence, frame)

    def save(
        self, sequence: str, frame: str, revision: int, boxes: list[BoxAnnotation],
        dontcare: list[tuple[float, float, float, float]] | None = None, user: str | None = None,
        deleted: list[BoxAnnotation] | None = None, painted: PaintedLabels | None = None,
    ) -> FrameAnnotation:
        """Save ``boxes`` as the revision after ``revision``; raise :class:`ConflictError` if stale.

        ``painted``: the frame's hand-painted point labels (:mod:`latte.point_labels`), replacing the
        saved ones; ``None`` keeps them (the caller checks them against the scan's point count).

        ``dontcare`` replaces the frame's DontCare regions; ``None`` keeps the saved ones.
        ``user``: who saved it (:func:`check_user`), kept in the frame's history with the time.
        ``deleted``: boxes the annotator deleted that no saved revision held, remembered with the
        boxes this save removes (:mod:`latte.deleted`).
        """
        if user is not None:
            check_user(user)
        # What is written must read back: a box the schema refuses (a label not in the class table,
        # a size out of range) is refused here, not found later as a corrupt file.
        boxes = parse_boxes([b.to_json() for b in boxes])
        regions = None if dontcare is None else parse_regions([list(r) for r in dontcare])
        self._step("validated")
        with self._lock:
            current, record = self._read_record(sequence, frame)
            if revision != current.revision:
                raise ConflictError(sequence, frame, revision, current.revision)
            return self._write(current, record, boxes, regions, user, deleted or (), painted)

    def painted(self, annotation: FrameAnnotation) -> PaintedLabels:
        """The hand-painted point labels of a loaded revision (none painted: empty)."""
        if not annotation.painted:
            return PaintedLabels.empty()
        try:
            return read_painted(self._painted_path(annotation.sequence, annotation.frame, annotation.painted))
        except ValueError as exc:
            raise CorruptAnnotationError(str(exc)) from None

    def _painted_path(self, sequence: str, frame: str, revision: int) -> Path:
        return self.root / sequence / "labels" / frame / f"{revision}.npz"

    def update(self, sequence: str, frame: str,
               change: Callable[[FrameAnnotation], list[BoxAnnotation] | None],
               user: str | None = None) -> FrameAnnotation | None:
        """Read the frame, ``change`` its boxes and save them, with no save between the read and the
        write (``change`` runs under the store's lock: keep it quick).  ``change`` answers the new
        boxes, or None to leave the frame as it is; a change that changes nothing writes nothing.
        Returns the new revision's annotation, or None when nothing was written."""
        if user is not None:
            check_user(user)
        with self._lock:
            current, record = self._read_record(sequence, frame)
            boxes = change(current)
            if boxes is None or [b.to_json() for b in boxes] == [b.to_json() for b in current.boxes]:
                return None
            boxes = parse_boxes([b.to_json() for b in boxes])
            self._step("validated")
            return self._write(current, record, boxes, None, user)

    def _step(self, name: str) -> None:
        if self.fault is not None:
            self.fault(name)

    def _write(self, current: FrameAnnotation, previous: dict | None, boxes: list[BoxAnnotation],
               dontcare: list | None, user: str | None, deleted=(), painted: PaintedLabels | None = None
               ) -> FrameAnnotation:
        """Write the revision after ``current`` (its file's record ``previous``); the lock is held."""
        sequence, frame = current.sequence, current.frame
        regions = current.dontcare if dontcare is None else tuple(tuple(r) for r in dontcare)
        labelled = current.painted
        if painted is not None:  # written before the frame file names it: a crash leaves only an unused file
            labelled = current.revision + 1 if len(painted) else 0
            if labelled:
                path = self._painted_path(sequence, frame, labelled)
                path.parent.mkdir(parents=True, exist_ok=True)
                write_painted(path, painted)
        new = FrameAnnotation(sequence, frame, current.revision + 1, tuple(boxes), regions,
                              remember(current.boxes, current.deleted, boxes, deleted), labelled)
        record = dict(new.to_json(), saved_at=time.time(), user=user)
        history = self._history_path(sequence, frame)
        history.parent.mkdir(parents=True, exist_ok=True)  # the sequence's folder with it
        atomic_write(self._path(sequence, frame), json.dumps(record, indent=1, allow_nan=False).encode())
        self._step("frame_written")
        with open(history, "a+b") as log:
            last = last_revision(log)
            lines = [record]
            if previous is not None and last < current.revision:  # a crash left its line out: the frame has it
                lines.insert(0, previous)
            log.write(b"".join(json.dumps(r, allow_nan=False).encode() + b"\n" for r in lines))
            log.flush()
            os.fsync(log.fileno())
        self._step("history_appended")
        self._note_revision(sequence, frame, new.revision)
        self._step("logged")
        self.saves += 1
        return new

    def _note_revision(self, sequence: str, frame: str, revision: int) -> None:
        """Append the save to the sequence's revision log (after the frame file: the log never runs ahead)."""
        index = self._index(sequence)
        index[frame] = revision
        path = self.root / sequence / "revisions.log"
        if self._log_lines[sequence] > 2 * len(index) + 1000:  # mostly old revisions: write it anew
            self._write_log(sequence, path, index)
            return
        with open(path, "ab") as log:
            log.write(f"{frame} {revision}\n".encode())
            log.flush()
            os.fsync(log.fileno())
        self._log_lines[sequence] += 1

    def _write_log(self, sequence: str, path: Path, index: dict[str, int]) -> None:
        atomic_write(path, "".join(f"{f} {r}\n" for f, r in sorted(index.items())).encode())
        self._log_lines[sequence] = len(index)

    def _index(self, sequence: str) -> dict[str, int]:
        """The sequence's {frame: revision}, read once from its log (or, the first time, from the frames)."""
        if sequence in self._revisions:
            return self._revisions[sequence]
        folder = self.root / sequence
        log = folder / "revisions.log"
        index: dict[str, int] = {}
        self._log_lines[sequence] = 0
        if log.is_file():
            data = log.read_bytes()
            lines = data[: data.rfind(b"\n") + 1].decode("utf-8", "replace").splitlines()  # a torn last line: not one
            for line in lines:
                frame, _, revision = line.partition(" ")
                if _SAFE.match(frame) and revision.isdigit():
                    index[frame] = int(revision)
            self._log_lines[sequence] = len(lines)
            if not data.endswith(b"\n") and data:
                self._write_log(sequence, log, index)  # drop the torn tail before anything is appended
        elif folder.is_dir():
            index = self._scan_revisions(folder)
            self._write_log(sequence, log, index)
        self._revisions[sequence] = index
        return index

    @staticmethod
    def _scan_revisions(folder: Path) -> dict[str, int]:
        out = {}
        for path in folder.glob("*.json"):
            if path.name == "tracks.json":
                continue
            try:
                out[path.stem] = int(json.loads(path.read_bytes())["revision"])
            except (ValueError, KeyError, TypeError, OSError):
                out[path.stem] = -1  # present but unreadable: the page marks it
        return out

    TRACK_ID_BLOCK = 64  # ids reserved on disk at a time: one file write per block, not per new box

    def allocate_track_ids(self, sequence: str, count: int = 1) -> list[int]:
        """Reserve ``count`` new track ids of a sequence, never handed out before (survives restarts).

        The counter is one small file, replaced atomically, that names the end of the block of
        ids this store hands out from memory (a restart skips the rest of a block: ids may have
        gaps, never repeats).  A store without one (saved by an older version) starts above the
        largest track id its frames hold, read once.
        """
        if count < 1:
            return []
        with self._lock:
            path = self.root / _check_id(sequence, "sequence") / "tracks.json"
            if sequence not in self._track_ids:
                try:
                    start = int(json.loads(path.read_bytes())["next"])
                except FileNotFoundError:
                    start = self._max_saved_track_id(sequence) + 1
                except (ValueError, KeyError, TypeError) as exc:
                    raise CorruptAnnotationError(f"track id counter {path} is corrupt ({exc}): move it away and "
                                                 "it is rebuilt from the saved frames") from None
                self._track_ids[sequence] = (start, start)
            start, end = self._track_ids[sequence]
            if start + count > end:
                end = start + count + self.TRACK_ID_BLOCK
                path.parent.mkdir(parents=True, exist_ok=True)
                atomic_write(path, json.dumps({"next": end}).encode())  # on disk before any id of it is out
            self._track_ids[sequence] = (start + count, end)
            return list(range(start, start + count))

    def _max_saved_track_id(self, sequence: str) -> int:
        folder = self.root / sequence
        ids = [b.track_id for p in folder.glob("*.json") if p.name != "tracks.json"
               for b in self._read(sequence, p.stem).boxes if b.track_id is not None] if folder.is_dir() else []
        return max(ids, default=-1)

    def revisions(self, sequence: str) -> dict[str, int]:
        """Return ``{frame id: revision}`` of every saved frame of a sequence (from its revision log,
        kept in memory: no frame file is read)."""
        with self._lock:
            return dict(self._index(_check_id(sequence, "sequence")))

    def revision_list(self, sequence: str, frame: str) -> list[dict]:
        """``[{revision, user, time, boxes}]`` of every saved revision of a frame, oldest first (``time``
        an ISO 8601 UTC string, ``boxes`` their number; ``user`` None where nobody was named)."""
        out = []
        for record in self.history(sequence, frame):
            stamp = record.get("saved_at")
            when = (datetime.fromtimestamp(stamp, UTC).isoformat(timespec="seconds")
                    if isinstance(stamp, int | float) else None)
            out.append({"revision": record.get("revision"), "user": record.get("user"), "time": when,
                        "boxes": len(record.get("boxes") or [])})
        return out

    def restore(self, sequence: str, frame: str, revision: int, old: int, user: str | None = None) -> FrameAnnotation:
        """Save revision ``old``'s boxes, regions and painted labels as the revision after ``revision`` (history is
        never rewritten: the restored state is a new revision); ConflictError if ``revision`` is stale,
        KeyError when ``old`` was never saved."""
        record = next((r for r in self.history(sequence, frame) if r.get("revision") == old), None)
        if record is None:
            raise UnknownRevisionError(f"{sequence}/{frame} has no revision {old}")
        painted = _painted_revision(record, old) or 0  # a history line naming none that fits: none
        labels = self.painted(FrameAnnotation(sequence, frame, old, (), painted=painted))
        return self.save(sequence, frame, revision, parse_boxes(record.get("boxes")),
                         parse_regions(record.get("dontcare", [])), user=user, painted=labels)

    def history(self, sequence: str, frame: str) -> list[dict]:
        """Return every saved revision of a frame, oldest first, one record each: the revisions the
        frame file reached (a line that does not parse, or names a revision beyond the frame's, is
        left out; of a revision written twice the last line counts; the frame's own revision is
        there even where a crash kept its line out of the history file)."""
        path = self._history_path(_check_id(sequence, "sequence"), _check_id(frame, "frame"))
        with self._lock:
            current, record = self._read_record(sequence, frame)
            try:
                raw = path.read_bytes()
            except FileNotFoundError:
                raw = b""
        by_revision = records_by_revision(raw, current.revision)
        if record is not None and current.revision not in by_revision:
            by_revision[current.revision] = record
        return [by_revision[r] for r in sorted(by_revision)]
