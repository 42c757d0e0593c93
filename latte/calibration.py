"""KITTI camera-LiDAR calibration and projection of LiDAR points to pixels.

Frames (each written once, here):

* velo: Velodyne LiDAR, x forward, y left, z up (metres).
* cam: the reference camera 0, x right, y down, z forward.
* rect: camera 0 after rectification (``R0_rect``); KITTI labels live here.
* image: pixels of the left colour camera (camera 2), u right, v down.

``T_cam_velo`` (4, 4) takes homogeneous velo points to cam, ``R0_rect`` (3, 3)
takes cam to rect, and ``P2`` (3, 4) projects rect points to image pixels.
Two file formats are read: the object benchmark's ``calib/<frame>.txt`` and the
raw recordings' ``calib_cam_to_cam.txt`` + ``calib_velo_to_cam.txt``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

# One near-plane rule for every projection (python and the page): a point has a pixel only
# this far (m, rectified depth) in front of the camera; box edges crossing it are cut there.
NEAR_PLANE = 0.1
KITTI_IMAGE_SIZE = (1242, 375)  # (width, height) of KITTI's colour camera, where a frame says nothing else


class CalibrationError(ValueError):
    """A calibration file is missing, unreadable or lacks a needed matrix."""


def read_calib_file(path: Path) -> dict[str, np.ndarray]:
    """Read a KITTI ``key: v1 v2 ...`` file into float64 arrays, skipping text values."""
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise CalibrationError(f"cannot read calibration file {path}: {exc.strerror}") from exc
    values: dict[str, np.ndarray] = {}
    for line in text.splitlines():
        key, sep, rest = line.partition(":")
        if not sep:
            continue
        try:
            values[key.strip()] = np.array([float(v) for v in rest.split()], dtype=np.float64)
        except ValueError:
            continue  # calib_time and other non-numeric fields
    return values


def _matrix(values: dict[str, np.ndarray], key: str, shape: tuple[int, int], path: Path) -> np.ndarray:
    if key not in values:
        raise CalibrationError(f"{path}: no {key!r} entry (found {sorted(values)})")
    flat = values[key]
    if flat.size != shape[0] * shape[1]:
        raise CalibrationError(f"{path}: {key!r} has {flat.size} values, expected {shape[0] * shape[1]}")
    return flat.reshape(shape)


def _homogeneous(rt: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :] = rt
    return out


def read_rigid_transform(path: Path) -> np.ndarray:
    """Read a raw-format ``R`` (3 x 3) + ``T`` (3) file (``calib_velo_to_cam.txt``,
    ``calib_imu_to_velo.txt``) into a (4, 4) transform."""
    values = read_calib_file(path)
    return _homogeneous(np.hstack([_matrix(values, "R", (3, 3), path), _matrix(values, "T", (3, 1), path)]))


@dataclass(frozen=True, eq=False)
class Calibration:
    """Frozen KITTI calibration: ``P2`` (3, 4), ``R0_rect`` (3, 3), ``T_cam_velo`` (4, 4).

    ``P2`` is the projection of the camera in use: KITTI's ``P2`` for its left colour camera,
    ``P3`` for the right one, ``[K | 0]`` for a SUSTechPOINTS camera."""

    P2: np.ndarray
    R0_rect: np.ndarray
    T_cam_velo: np.ndarray
    image_size: tuple[int, int] | None = None  # (width, height) when the file says

    def __post_init__(self) -> None:
        for name, shape in (("P2", (3, 4)), ("R0_rect", (3, 3)), ("T_cam_velo", (4, 4))):
            array = np.array(getattr(self, name), dtype=np.float64)
            if array.shape != shape or not np.all(np.isfinite(array)):
                raise CalibrationError(f"{name} must be a finite {shape} matrix, got shape {array.shape}")
            array.setflags(write=False)
            object.__setattr__(self, name, array)

    @classmethod
    def from_object_file(cls, path: Path, camera: int = 2) -> Calibration:
        """Load the object benchmark format (``P2``, ``R0_rect``, ``Tr_velo_to_cam``); ``camera`` 3 takes
        ``P3`` (the right colour camera) as the projection."""
        values = read_calib_file(path)
        return cls(
            P2=_matrix(values, f"P{camera}", (3, 4), path),
            R0_rect=_matrix(values, "R0_rect", (3, 3), path),
            T_cam_velo=_homogeneous(_matrix(values, "Tr_velo_to_cam", (3, 4), path)),
        )

    @classmethod
    def from_raw_files(cls, cam_to_cam: Path, velo_to_cam: Path, camera: int = 2) -> Calibration:
        """Load the raw format (``P_rect_02``, ``R_rect_00``; ``R``, ``T``); ``camera`` 3 takes
        ``P_rect_03`` and ``S_rect_03`` (the right colour camera)."""
        cam = read_calib_file(cam_to_cam)
        size = None
        key = f"S_rect_{camera:02d}"
        if key in cam and cam[key].size == 2:
            size = (int(round(cam[key][0])), int(round(cam[key][1])))
        return cls(
            P2=_matrix(cam, f"P_rect_{camera:02d}", (3, 4), cam_to_cam),
            R0_rect=_matrix(cam, "R_rect_00", (3, 3), cam_to_cam),
            T_cam_velo=read_rigid_transform(velo_to_cam),
            image_size=size,
        )

    @classmethod
    def from_sustech_file(cls, path: Path) -> Calibration:
        """Load a SUSTechPOINTS camera file (JSON: ``extrinsic``, 16 numbers row-major, LiDAR to
        camera; ``intrinsic``, 9 numbers row-major): P2 = [K | 0], no rectification."""
        from latte.jsonfile import read_json

        data = read_json(path, CalibrationError, "calibration file ")
        if not isinstance(data, dict):
            raise CalibrationError(f"{path}: a JSON object with 'extrinsic' and 'intrinsic' is expected")
        values = {}
        for key, n in (("extrinsic", 16), ("intrinsic", 9)):
            raw = data.get(key)
            if not isinstance(raw, list) or len(raw) != n or not all(
                    isinstance(v, int | float) and not isinstance(v, bool) for v in raw):
                raise CalibrationError(f"{path}: {key!r} must be {n} numbers")
            values[key] = np.array(raw, dtype=np.float64)
        p2 = np.zeros((3, 4))
        p2[:, :3] = values["intrinsic"].reshape(3, 3)
        return cls(P2=p2, R0_rect=np.eye(3), T_cam_velo=values["extrinsic"].reshape(4, 4))

    @property
    def T_rect_velo(self) -> np.ndarray:
        """Return the (4, 4) transform from velo to the rectified camera frame."""
        r = np.eye(4)
        r[:3, :3] = self.R0_rect
        return r @ self.T_cam_velo

    @property
    def T_velo_rect(self) -> np.ndarray:
        """Return the (4, 4) transform from the rectified camera frame to velo."""
        return np.linalg.inv(self.T_rect_velo)

    def velo_to_rect(self, xyz: np.ndarray) -> np.ndarray:
        """Map (N, 3) velo points to (N, 3) rectified camera coordinates (float64)."""
        xyz = np.asarray(xyz, dtype=np.float64)[:, :3]
        t = self.T_rect_velo
        return xyz @ t[:3, :3].T + t[:3, 3]

    def rect_to_velo(self, xyz: np.ndarray) -> np.ndarray:
        """Map (N, 3) rectified camera points to (N, 3) velo coordinates (float64)."""
        xyz = np.asarray(xyz, dtype=np.float64)[:, :3]
        t = self.T_velo_rect
        return xyz @ t[:3, :3].T + t[:3, 3]

    def project_rect(self, xyz_rect: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Project (N, 3) rect points; return pixels (N, 2) and depth (N,) along the optical axis.

        Pixels of points nearer the camera than :data:`NEAR_PLANE` (or behind it) are NaN.
        """
        xyz_rect = np.asarray(xyz_rect, dtype=np.float64)
        homo = xyz_rect @ self.P2[:, :3].T + self.P2[:, 3]
        depth = homo[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            uv = homo[:, :2] / depth[:, None]
        uv[xyz_rect[:, 2] < NEAR_PLANE] = np.nan
        return uv, xyz_rect[:, 2]

    def project_velo(self, xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Project (N, 3+) velo points to image pixels (N, 2) and camera depth (N,)."""
        return self.project_rect(self.velo_to_rect(xyz))

    def in_image(self, uv: np.ndarray, depth: np.ndarray, width: int, height: int) -> np.ndarray:
        """Return an (N,) bool mask of projections in front of the camera and inside the image."""
        with np.errstate(invalid="ignore"):
            return (
                (depth >= NEAR_PLANE)
                & (uv[:, 0] >= 0)
                & (uv[:, 0] < width)
                & (uv[:, 1] >= 0)
                & (uv[:, 1] < height)
            )
