"""The stretches of the drives' static worlds the page paints, put together once and kept while their
scans' saved boxes stay as they are (:mod:`latte.world`)."""

from __future__ import annotations

import threading
from collections import OrderedDict

from latte.world import WorldCloud
from latte.world_scans import stretch_world


class WorldCache:
    """The last ``capacity`` stretches asked for, each keyed by its frames and their saved revisions (a box
    saved in one of them changes which points are static: the stretch is put together again).  Putting
    one together (seconds) holds up only those who ask for that one."""

    def __init__(self, capacity: int = 2):
        self.capacity = capacity
        self._worlds: OrderedDict[tuple, WorldCloud] = OrderedDict()
        self._lock = threading.Lock()  # over the kept stretches
        self._building: dict[tuple, threading.Lock] = {}  # one lock a stretch being put together: a second asker waits

    def get(self, seq, frames: tuple[str, ...], store, poses, settings, factor: int | None = None) -> WorldCloud:
        revisions = store.revisions(seq.id)
        key = (seq.id, frames, tuple(revisions.get(f, 0) for f in frames), id(poses), factor)
        with self._lock:
            world = self._kept(key)
            if world is not None:
                return world
            building = self._building.setdefault(key, threading.Lock())
        with building:
            with self._lock:
                world = self._kept(key)
            if world is None:
                world = stretch_world(seq, frames, store, poses, settings, factor=factor)
                with self._lock:
                    self._worlds[key] = world
                    while len(self._worlds) > self.capacity:
                        self._worlds.popitem(last=False)
                    self._building.pop(key, None)
            return world

    def _kept(self, key: tuple) -> WorldCloud | None:
        world = self._worlds.get(key)
        if world is not None:
            self._worlds.move_to_end(key)
        return world
