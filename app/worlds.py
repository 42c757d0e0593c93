"""The stretches of the drives' static worlds the page paints, put together once and kept while their
scans' saved boxes stay as they are (:mod:`latte.world`)."""

from __future__ import annotations

import threading
from collections import OrderedDict

from latte.world import WorldCloud
from latte.world_scans import stretch_world


class WorldCache:
    """The last ``capacity`` stretches asked for, each keyed by its frames and their saved revisions (a box
    saved in one of them changes which points are static: the stretch is put together again)."""

    def __init__(self, capacity: int = 2):
        self.capacity = capacity
        self._worlds: OrderedDict[tuple, WorldCloud] = OrderedDict()
        self._lock = threading.Lock()  # one stretch put together at a time: the second asker waits for it

    def get(self, seq, frames: tuple[str, ...], store, poses, settings, factor: int | None = None) -> WorldCloud:
        revisions = store.revisions(seq.id)
        key = (seq.id, frames, tuple(revisions.get(f, 0) for f in frames), id(poses), factor)
        with self._lock:
            world = self._worlds.get(key)
            if world is None:
                world = stretch_world(seq, frames, store, poses, settings, factor=factor)
                self._worlds[key] = world
                while len(self._worlds) > self.capacity:
                    self._worlds.popitem(last=False)
            self._worlds.move_to_end(key)
            return world
