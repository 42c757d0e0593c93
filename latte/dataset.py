"""Discover KITTI-style recordings on disk and load their frames by id.

Five layouts are recognised anywhere under the data folder:

* ``kitti_object``: a folder (``training/``, ``testing/``) with ``velodyne/*.bin``
  and per-frame ``calib/*.txt``, ``image_2/*.png`` (and ``image_3/`` where present),
  optional ``label_2/*.txt``.
* ``kitti_raw``: a ``<drive>_sync`` folder with ``velodyne_points/data/*.bin``,
  ``image_02/data/*.png`` (and ``image_03/data/`` where present), optional ``oxts/data/*.txt``, and the date folder's
  ``calib_cam_to_cam.txt`` + ``calib_velo_to_cam.txt`` beside it.  The synthetic
  demo data is written in this layout.
* ``latte``: the seed tool's ``<drive>/bin_data/*.bin`` + ``<drive>/image/*.png``,
  with raw-format calibration files in ``<drive>/calib/`` or a ``calib/`` folder
  next to the drive.
* ``sustechpoints``: a SUSTechPOINTS scene, ``<scene>/lidar/<frame>.pcd``, with
  ``camera/<camera>/<frame>.jpg`` and ``calib/camera/<camera>.json`` (every camera that
  has both; ``front`` first, else the first by name) and ``label/<frame>.json``.
* ``point_files``: a folder of ``.pcd`` / ``.ply`` scans (no camera), a sequence in
  file-name order.

A frame's cameras (:attr:`FrameRef.cameras`) are all listed; its ``image`` and ``calib`` are
the first one's, the camera every fusion uses unless told another (:meth:`FrameRef.camera`).

Ids: a sequence id is a readable slug of its folder names, unique within the
data folder; a frame id is the file stem (``000123``).  Request values are only
ever looked up in this index, never joined into paths.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path

import numpy as np
from PIL import Image

from latte.calibration import Calibration, CalibrationError

_SAFE_ID = re.compile(r"^[A-Za-z0-9_.-]+$")
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")
RAW_CALIB = ("calib_cam_to_cam.txt", "calib_velo_to_cam.txt")
POINT_FILE_SUFFIXES = (".pcd", ".ply")


class DatasetError(ValueError):
    """A frame's file is missing, truncated or unreadable; the message names the file."""


class UnknownIdError(KeyError):
    """A sequence or frame id is not in the dataset index."""

    def __str__(self) -> str:  # KeyError quotes its argument; keep the sentence readable
        return str(self.args[0])


@dataclass(frozen=True)
class CameraRef:
    """One camera of a frame: its ``name`` (the layout's folder name, ``image_2``, ``front``), its
    image, and its calibration (files and format as :class:`FrameRef`'s; ``number``: the camera's
    number in KITTI's calibration files, 2 for ``P2`` / ``P_rect_02``)."""

    name: str
    image: Path | None
    calib: tuple[Path, ...]
    calib_format: str
    number: int = 2


@dataclass(frozen=True)
class FrameRef:
    """Where one frame's files are; ``None`` where the recording has no such file."""

    sequence_id: str
    frame_id: str
    index: int
    velodyne: Path
    image: Path | None
    calib: tuple[Path, ...]
    calib_format: str  # "object" (one file), "raw" (cam_to_cam, velo_to_cam), "sustech" (camera JSON) or "none"
    label: Path | None = None
    oxts: Path | None = None
    cameras: tuple[CameraRef, ...] = ()
    camera_number: int = 2  # of the camera ``image`` and ``calib`` are (see CameraRef.number)
    camera_name: str | None = None  # set by camera(): None is the first camera

    @property
    def camera_names(self) -> list[str]:
        return [c.name for c in self.cameras]

    def camera(self, name: str | None) -> FrameRef:
        """This frame seen by camera ``name`` (None or the first camera's name: this frame): the same
        scan with that camera's image and calibration.  Raises :class:`UnknownIdError` for a name the
        frame has no camera of (request values are looked up here, never joined into paths)."""
        if name is None or (self.cameras and name == self.cameras[0].name and self.camera_name is None):
            return self
        for cam in self.cameras:
            if cam.name == name:
                return replace(self, image=cam.image, calib=cam.calib, calib_format=cam.calib_format,
                               camera_number=cam.number, camera_name=cam.name)
        raise UnknownIdError(f"frame {self.sequence_id}/{self.frame_id} has no camera {name!r:.40} "
                             f"(it has {self.camera_names})")


@dataclass(frozen=True)
class Sequence:
    """One recording: an ordered tuple of frames sharing a layout."""

    id: str
    layout: str
    root: Path
    frames: tuple[FrameRef, ...]

    @property
    def frame_ids(self) -> list[str]:
        return [f.frame_id for f in self.frames]

    @property
    def is_sequence(self) -> bool:
        """Frames in time order (tracking applies), not a set of unrelated frames (KITTI object)."""
        return self.layout != "kitti_object"

    @cached_property
    def _by_id(self) -> dict[str, FrameRef]:
        return {f.frame_id: f for f in self.frames}

    @property
    def has_images(self) -> bool:
        return any(f.image is not None for f in self.frames)

    @property
    def has_calibration(self) -> bool:
        return any(f.calib for f in self.frames)

    def frame(self, frame_id: str) -> FrameRef:
        """Return the frame with this id or raise :class:`UnknownIdError` (a dict lookup: long drives too)."""
        ref = self._by_id.get(frame_id) if isinstance(frame_id, str) else None
        if ref is None:
            raise UnknownIdError(f"sequence {self.id!r} has no frame {frame_id!r}")
        return ref


def load_points(path: Path) -> np.ndarray:
    """Read a scan into an (N, 4) float32 array [x, y, z, reflectance], LiDAR frame: a KITTI
    ``.bin``, or a ``.pcd`` / ``.ply`` file (:mod:`latte.pointfiles`).

    Raises :class:`DatasetError` naming the file when it cannot be read, when a ``.bin``'s
    size is not a multiple of 16 bytes (4 float32 per point) or when it holds non-finite
    coordinates (a PCD's NaN points, an organised cloud's missing returns, are left out).
    """
    if Path(path).suffix.lower() in POINT_FILE_SUFFIXES:
        from latte.pointfiles import PointFileError, load_point_file

        try:
            return load_point_file(path)
        except PointFileError as exc:
            raise DatasetError(str(exc)) from None
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise DatasetError(f"cannot read point cloud {path}: {exc.strerror or exc}") from exc
    if len(data) % 16:
        raise DatasetError(
            f"point cloud {path} is truncated or not a KITTI scan: "
            f"{len(data)} bytes is not a multiple of 16 (4 float32 per point)"
        )
    points = np.frombuffer(data, dtype="<f4").reshape(-1, 4)
    if not np.all(np.isfinite(points[:, :3])):
        bad = int(np.count_nonzero(~np.isfinite(points[:, :3]).all(axis=1)))
        raise DatasetError(f"point cloud {path} has {bad} points with NaN or infinite coordinates")
    return points


def load_image(path: Path) -> np.ndarray:
    """Read an image file as an (H, W, 3) uint8 RGB array; raises OSError (unreadable or not an image)."""
    with Image.open(path) as image:
        return np.asarray(image.convert("RGB"))


def load_calibration(ref: FrameRef) -> Calibration:
    """Return the frame's calibration or raise :class:`CalibrationError` naming the file."""
    if not ref.calib:
        raise CalibrationError(f"frame {ref.sequence_id}/{ref.frame_id} has no calibration file")
    if ref.calib_format == "object":
        return Calibration.from_object_file(ref.calib[0], ref.camera_number)
    if ref.calib_format == "sustech":
        return Calibration.from_sustech_file(ref.calib[0])
    return Calibration.from_raw_files(*ref.calib, camera=ref.camera_number)


def _stems(folder: Path, suffixes: tuple[str, ...]) -> dict[str, Path]:
    if not folder.is_dir():
        return {}
    out = {}
    for entry in sorted(folder.iterdir()):
        if entry.suffix.lower() in suffixes and entry.is_file() and _SAFE_ID.match(entry.stem):
            out.setdefault(entry.stem, entry)
    return out


def _raw_calib(folder: Path) -> tuple[Path, ...]:
    paths = tuple(folder / name for name in RAW_CALIB)
    return paths if all(p.is_file() for p in paths) else ()


def _with_cameras(stem: str, cameras: list[tuple[CameraRef, dict[str, Path]]], calib: tuple[Path, ...] | None = None,
                  **fields) -> dict:
    """A frame's fields with its cameras (those with an image of it) and the first one's image; ``calib``
    the frame's calibration (None: its first camera's, where each camera has its own file)."""
    mine = tuple(CameraRef(cam.name, images[stem], cam.calib, cam.calib_format, cam.number)
                 for cam, images in cameras if stem in images)
    first = mine[0] if mine else None
    if calib is None:
        calib = first.calib if first else (cameras[0][0].calib if cameras else ())
    return dict(fields, image=first.image if first else None, calib=calib, cameras=mine,
                camera_number=first.number if first else 2)


def _object_sequence(folder: Path) -> list[dict]:
    calibs = _stems(folder / "calib", (".txt",))
    labels = _stems(folder / "label_2", (".txt",))
    images = {n: _stems(folder / f"image_{n}", IMAGE_SUFFIXES) for n in (2, 3)}
    frames = []
    for stem, path in _stems(folder / "velodyne", (".bin",)).items():
        calib = (calibs[stem],) if stem in calibs else ()
        cameras = [(CameraRef(f"image_{n}", None, calib, "object", n), images[n]) for n in (2, 3) if images[n]]
        frames.append(_with_cameras(stem, cameras, calib, frame_id=stem, velodyne=path, calib_format="object",
                                    label=labels.get(stem)))
    return frames


def _raw_sequence(folder: Path) -> list[dict]:
    oxts = _stems(folder / "oxts" / "data", (".txt",))
    calib = _raw_calib(folder.parent)
    cameras = [(CameraRef(f"image_0{n}", None, calib, "raw", n), images) for n in (2, 3)
               if (images := _stems(folder / f"image_0{n}" / "data", IMAGE_SUFFIXES))]
    return [_with_cameras(stem, cameras, calib, frame_id=stem, velodyne=path, calib_format="raw", oxts=oxts.get(stem))
            for stem, path in _stems(folder / "velodyne_points" / "data", (".bin",)).items()]


def _latte_sequence(folder: Path) -> list[dict]:
    calib = _raw_calib(folder / "calib") or _raw_calib(folder.parent / "calib") or _raw_calib(folder)
    images = _stems(folder / "image", IMAGE_SUFFIXES)
    cameras = [(CameraRef("image", None, calib, "raw", 2), images)] if images else []
    return [_with_cameras(stem, cameras, calib, frame_id=stem, velodyne=path, calib_format="raw")
            for stem, path in _stems(folder / "bin_data", (".bin",)).items()]


def _sustech_cameras(folder: Path) -> list[tuple[str, Path]]:
    """The scene's cameras that have both images and a calibration file: ``front`` first, then by name."""
    found = []
    for camera in sorted((p for p in (folder / "camera").glob("*") if p.is_dir()),
                         key=lambda p: (p.name != "front", p.name)):
        if not _SAFE_ID.match(camera.name):
            continue
        for calib in (folder / "calib" / "camera" / f"{camera.name}.json", folder / "calib" / f"{camera.name}.json"):
            if calib.is_file():
                found.append((camera.name, calib))
                break
    return found


def _sustech_sequence(folder: Path) -> list[dict]:
    cameras = [(CameraRef(name, None, (calib,), "sustech"), _stems(folder / "camera" / name, IMAGE_SUFFIXES))
               for name, calib in _sustech_cameras(folder)]
    labels = _stems(folder / "label", (".json",))
    return [_with_cameras(stem, cameras, frame_id=stem, velodyne=path, calib_format="sustech", label=labels.get(stem))
            for stem, path in _stems(folder / "lidar", POINT_FILE_SUFFIXES + (".bin",)).items()]


def _point_file_sequence(folder: Path) -> list[dict]:
    return [dict(frame_id=stem, velodyne=path, image=None, calib=(), calib_format="none")
            for stem, path in _stems(folder, POINT_FILE_SUFFIXES).items()]


def _has_point_files(folder: Path) -> bool:
    try:
        return any(p.suffix.lower() in POINT_FILE_SUFFIXES and p.is_file() for p in folder.iterdir())
    except OSError:
        return False


def _layout_of(folder: Path) -> str | None:
    if (folder / "velodyne").is_dir() and ((folder / "calib").is_dir() or (folder / "image_2").is_dir()):
        return "kitti_object"
    if (folder / "velodyne_points" / "data").is_dir():
        return "kitti_raw"
    if (folder / "bin_data").is_dir():
        return "latte"
    if (folder / "lidar").is_dir() and _has_point_files(folder / "lidar"):
        return "sustechpoints"
    if _has_point_files(folder):
        return "point_files"
    return None


_READERS = {"kitti_object": _object_sequence, "kitti_raw": _raw_sequence, "latte": _latte_sequence,
            "sustechpoints": _sustech_sequence, "point_files": _point_file_sequence}


def _slug(parts: list[str]) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", "-".join(parts)).strip("-.") or "sequence"


def _readable_parts(folder: Path, layout: str) -> list[str]:
    # "training" alone says little; name object sets after the folder holding them.
    if layout == "kitti_object":
        return [folder.parent.name, folder.name]
    return [folder.name]


def _unique_ids(found: list[tuple[Path, str]], root: Path) -> list[str]:
    """Name each sequence by its folder; prefix ancestors only where names collide."""
    ids = [_slug(_readable_parts(folder, layout)) for folder, layout in found]
    depth = 1
    while len(set(ids)) < len(ids) and depth < 32:
        counts = {i: ids.count(i) for i in ids}
        for k, (folder, layout) in enumerate(found):
            if counts[ids[k]] > 1:
                rel = folder.resolve().relative_to(root.resolve()).parts if folder != root else ()
                ancestors = list(rel[:-1])[-depth:]
                ids[k] = _slug(ancestors + _readable_parts(folder, layout))
        depth += 1
    return ids


class Dataset:
    """The index of every sequence found under a data folder."""

    def __init__(self, root: Path, sequences: list[Sequence]):
        self.root = root
        self.sequences: dict[str, Sequence] = {s.id: s for s in sequences}

    @classmethod
    def discover(cls, root: Path | str) -> Dataset:
        """Walk ``root`` (one sequence or a folder of many) and index every sequence found."""
        root = Path(root)
        if not root.is_dir():
            raise DatasetError(f"data folder {root} does not exist or is not a folder")
        found: list[tuple[Path, str]] = []
        for dirpath, dirnames, _ in os.walk(root):
            folder = Path(dirpath)
            layout = _layout_of(folder)
            if layout is not None:
                found.append((folder, layout))
                dirnames[:] = []  # a sequence's own sub-folders hold no further sequences
            else:
                dirnames[:] = sorted(d for d in dirnames if not d.startswith("."))
        found.sort(key=lambda item: str(item[0]))
        sequences = []
        for seq_id, (folder, layout) in zip(_unique_ids(found, root), found, strict=True):
            frames = tuple(
                FrameRef(sequence_id=seq_id, index=i, **fields)
                for i, fields in enumerate(_READERS[layout](folder))
            )
            if frames:
                sequences.append(Sequence(id=seq_id, layout=layout, root=folder, frames=frames))
        return cls(root, sequences)

    def sequence(self, sequence_id: str) -> Sequence:
        """Return the sequence with this id or raise :class:`UnknownIdError`."""
        try:
            return self.sequences[sequence_id]
        except KeyError:
            raise UnknownIdError(f"no sequence {sequence_id!r} in {self.root}") from None

    def frame(self, sequence_id: str, frame_id: str) -> FrameRef:
        """Return the frame with these ids or raise :class:`UnknownIdError`."""
        return self.sequence(sequence_id).frame(frame_id)
