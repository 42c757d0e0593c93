"""An export written to disk file by file as it is made, and resumed where it stopped: a manifest,
``.latte-export.json`` in the output folder, names each frame written and the revision it was
written at; a later run leaves out the frames whose revision is the same and whose files are there."""

from __future__ import annotations

import json
from collections.abc import MutableMapping
from pathlib import Path

from latte.atomic import atomic_write

MANIFEST = ".latte-export.json"


class ResumableFiles(MutableMapping):
    """A mapping of relative path -> bytes that writes each file (atomically) as it is set, and notes
    ``labels/<frame>.label`` (a frame's last file) in the manifest with the frame's revision."""

    def __init__(self, folder: Path, fmt: str, with_scans: bool):
        self.folder = Path(folder)
        self.manifest = self.folder / MANIFEST
        self.kind = {"format": fmt, "with_scans": with_scans}
        self.frames: dict[str, int] = {}
        try:
            doc = json.loads(self.manifest.read_text())
            if isinstance(doc, dict) and {k: doc.get(k) for k in self.kind} == self.kind and isinstance(
                    doc.get("frames"), dict):
                self.frames = {str(f): r for f, r in doc["frames"].items() if isinstance(r, int)}
        except (OSError, ValueError):
            pass  # none yet, or unreadable: everything is written
        self.revisions: dict[str, int] = {}
        self.written = 0
        self.skipped = 0
        self._names: list[str] = []

    def done(self, frame: str, revision: int) -> bool:
        """Whether ``frame`` was written before at ``revision`` (its label file still there)."""
        self.revisions[frame] = revision
        yes = self.frames.get(frame) == revision and (self.folder / "labels" / f"{frame}.label").is_file()
        self.skipped += yes
        return yes

    def __setitem__(self, name: str, payload: bytes) -> None:
        path = self.folder / name
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(path, payload)
        self.written += 1
        self._names.append(name)
        if name.startswith("labels/") and name.endswith(".label"):
            frame = name[len("labels/"):-len(".label")]
            self.frames[frame] = self.revisions[frame]
            atomic_write(self.manifest, json.dumps({**self.kind, "frames": self.frames}, indent=1).encode())

    def __getitem__(self, name: str) -> bytes:
        return (self.folder / name).read_bytes()

    def __delitem__(self, name: str) -> None:
        raise TypeError("an export's files are not taken back")

    def __iter__(self):
        return iter(self._names)

    def __len__(self) -> int:
        return len(self._names)
