"""What export and import share: their error, the formats, a box's geometry, a frame's image size and number."""

from __future__ import annotations

from PIL import Image

from latte.calibration import KITTI_IMAGE_SIZE, Calibration
from latte.dataset import FrameRef, Sequence
from latte.geometry import Box3D
from latte.labels.formats import FORMATS


class ExchangeError(ValueError):
    """An export or import that cannot be done as asked; the message says why."""


def check_format(fmt: str) -> None:
    if fmt not in FORMATS:
        raise ExchangeError(f"unknown format {fmt!r}; choose one of {', '.join(FORMATS)}")


def geometry_of(box: Box3D) -> list[float]:
    return [*box.center, *box.size, box.yaw]


def image_size(ref: FrameRef, calib: Calibration) -> tuple[int, int]:
    if ref.image is not None:
        try:
            with Image.open(ref.image) as image:
                return image.size
        except OSError:
            pass
    return calib.image_size or KITTI_IMAGE_SIZE


def read_scan(ref: FrameRef, settings):
    """A frame's scan as the server reads it (``settings``: the recording's, :meth:`Settings.for_recording`):
    its points and ground; raises ``DatasetError``."""
    from latte.frame import read_frame

    return read_frame(ref.velodyne, settings.ground, settings.oneclick)


def frame_number(seq: Sequence, ref: FrameRef) -> int:
    """KITTI tracking numbers frames by their file names where those are numbers."""
    return int(ref.frame_id) if all(f.frame_id.isdigit() for f in seq.frames) else ref.index
