"""A frame's history file, ``history/<frame>.jsonl``: one JSON record per saved revision, appended.
Reading it skips torn or damaged lines; appending first cuts a torn last line off."""

from __future__ import annotations

import json
import os


def records_by_revision(raw: bytes, newest: int) -> dict[int, dict]:
    """The history's records by revision: a line that does not parse, or names a revision beyond
    ``newest`` (the frame's own), is left out; of a revision written twice the last line counts."""
    by_revision: dict[int, dict] = {}
    for line in raw.split(b"\n"):
        try:
            item = json.loads(line)
        except ValueError:  # a torn or damaged line: the rest of the history still serves
            continue
        revision = item.get("revision") if isinstance(item, dict) else None
        if isinstance(revision, int) and not isinstance(revision, bool) and 0 < revision <= newest:
            by_revision[revision] = item
    return by_revision


def last_revision(log) -> int:
    """The revision of the last whole line of a history file open for ``a+b`` (0 when it has none);
    a torn last line (a crash mid-append) is cut off first, so the next line starts on its own."""
    pos = log.seek(0, os.SEEK_END)
    tail = b""
    while pos > 0 and tail.count(b"\n") < 2:
        step = min(1 << 16, pos)
        pos -= step
        log.seek(pos)
        tail = log.read(step) + tail
    if tail and not tail.endswith(b"\n"):
        cut = tail.rfind(b"\n") + 1
        log.truncate(pos + cut)
        tail = tail[:cut]
    log.seek(0, os.SEEK_END)
    for line in reversed(tail.splitlines()):
        try:
            return int(json.loads(line)["revision"])
        except (ValueError, KeyError, TypeError):
            continue
    return 0
