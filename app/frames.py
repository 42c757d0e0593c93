"""An LRU cache of prepared frames (``latte.frame.Frame``) with what serving them needs:
their wire bytes, their camera fusions and their whole-frame proposals.  A frame whose points the
page asked for is made ready in the background (its one-click index, its proposals): the page
asks for the next frame's points while the annotator works on this one, so that N finds it ready."""

from __future__ import annotations

import logging
import threading
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from latte.dataset import FrameRef
from latte.frame import Frame, SensorCache
from latte.fusion.camera import FusionCache
from latte.occlusion import RayImage
from latte.settings import Settings


@dataclass(frozen=True, eq=False)
class ServedFrame:
    """A prepared frame, its points (N x 4 float32) and ground mask (N uint8) as response bytes,
    and its camera fusions, computed when first asked for."""

    ref: FrameRef
    frame: Frame
    points_bytes: bytes
    ground_bytes: bytes
    fusion: FusionCache = field(default_factory=FusionCache)
    _proposals: dict = field(default_factory=dict, repr=False)  # id(fusion) -> (fusion, settings, proposals)
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    @cached_property
    def rays(self) -> RayImage:
        """The scan's returns by direction (:class:`latte.occlusion.RayImage`), made once."""
        return RayImage(self.frame.points, self.frame.ground)

    def proposals(self, fusion, config, compute: Callable[[], list]) -> list:
        """The frame's whole-frame proposals with ``fusion`` (None: the points alone) and ``config`` (the
        settings object they are made with), computed once by ``compute`` (they change only with the
        frame, its masks and the settings, the learned priors among them).  One set is kept per fusion: made
        with older settings, it is made again."""
        with self._lock:  # held while computing: one asking meanwhile (N while the frame warms) waits for these
            known = self._proposals.get(id(fusion))
            if known is None or known[0] is not fusion or known[1] is not config:
                known = self._proposals[id(fusion)] = (fusion, config, tuple(compute()))
            return list(known[2])


def serve_frame(ref: FrameRef, sensors: SensorCache | None = None, settings: Settings | None = None) -> ServedFrame:
    """Read and prepare a frame, with its recording's sensor and settings; raises ``DatasetError``
    naming a bad file."""
    settings = settings or Settings()
    frame = (sensors or SensorCache()).read(ref, settings.ground, settings.oneclick)
    return ServedFrame(ref, frame, np.ascontiguousarray(frame.points, dtype="<f4").tobytes(),
                       frame.ground.astype(np.uint8).tobytes())


class FrameCache:
    """Keep the ``capacity`` most recently used frames; safe across request threads.

    Two requests for a frame not yet loaded wait for one load, not two.
    """

    def __init__(self, capacity: int = 8, settings_of: Callable[[str], Settings] | None = None,
                 warm: Callable[[ServedFrame], None] | None = None):
        self.capacity = max(1, capacity)
        self.warm = warm  # what makes a frame ready (warm_later), run in the background
        self._pending: ServedFrame | None = None
        self._warming = False
        self._frames: OrderedDict[tuple[str, str], ServedFrame] = OrderedDict()
        self._loading: dict[tuple[str, str], threading.Lock] = {}
        self._lock = threading.Lock()
        self.loads = 0
        self.sensors = SensorCache()  # each recording's, measured on its first frame served
        self.settings_of = settings_of or (lambda _sequence: Settings())  # each recording's settings

    def _cached(self, key: tuple[str, str]) -> ServedFrame | None:
        frame = self._frames.get(key)
        if frame is not None:
            self._frames.move_to_end(key)
        return frame

    def get(self, ref: FrameRef) -> ServedFrame:
        key = (ref.sequence_id, ref.frame_id)
        with self._lock:
            frame = self._cached(key)
            if frame is not None:
                return frame
            loading = self._loading.setdefault(key, threading.Lock())
        with loading:  # other frames stay served meanwhile
            with self._lock:
                frame = self._cached(key)
            if frame is not None:
                return frame
            try:
                frame = serve_frame(ref, self.sensors, self.settings_of(ref.sequence_id))
                with self._lock:
                    self.loads += 1
                    self._frames[key] = frame
                    while len(self._frames) > self.capacity:
                        self._frames.popitem(last=False)
            finally:
                with self._lock:
                    self._loading.pop(key, None)
        return frame

    def warm_later(self, frame: ServedFrame) -> None:
        """Make ``frame`` ready in the background (``warm``), one frame at a time; of the frames
        asked for meanwhile only the newest is, when its turn comes (the page has moved on)."""
        if self.warm is None:
            return
        with self._lock:
            self._pending = frame
            if self._warming:
                return
            self._warming = True
        threading.Thread(target=self._warm_pending, name="warm-frames", daemon=True).start()

    def _warm_pending(self) -> None:
        while True:
            with self._lock:
                frame, self._pending = self._pending, None
                if frame is None:
                    self._warming = False
                    return
            try:
                self.warm(frame)
            except Exception:  # noqa: BLE001 - a request that needs it computes it again and says why
                logging.getLogger(__name__).exception("making %s/%s ready failed", frame.ref.sequence_id,
                                                      frame.ref.frame_id)
