"""Point cloud files beyond KITTI's ``.bin``: PCD (pypcd4) and PLY (plyfile), read into the
tool's (N, 4) float32 ``[x, y, z, reflectance]``.

What real recorders write, handled: PCD ``ascii``, ``binary`` and ``binary_compressed``;
PCL's padding fields (named ``_``, some with COUNT 0, which pypcd4 refuses: those take no
bytes and are dropped from the header before it reads the file); intensity under another
name (``intensity``, ``reflectance``, ``reflectivity``, ``remission``, ``i``) or missing
(reflectance 0); intensity in 0-255 or any other range (scaled into [0, 1]); points with
NaN coordinates (an organised cloud's missing returns: left out).
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

INTENSITY_NAMES = ("intensity", "reflectance", "reflectivity", "remission", "i")
SUFFIXES = (".pcd", ".ply")


class PointFileError(ValueError):
    """A point cloud file that cannot be read; the message names the file and why."""


def _reflectance(values: np.ndarray | None, n: int) -> np.ndarray:
    if values is None:
        return np.zeros(n, dtype=np.float32)
    values = np.nan_to_num(np.asarray(values, dtype=np.float64), nan=0.0, posinf=0.0, neginf=0.0)
    top = float(values.max()) if len(values) else 0.0
    if top > 1.0:  # 8-bit (0-255) or a sensor's own scale: into [0, 1] like KITTI's
        values = values / (255.0 if top <= 255.0 else top)
    return np.clip(values, 0.0, 1.0).astype(np.float32)


def _assemble(x, y, z, intensity) -> np.ndarray:
    xyz = np.column_stack([np.asarray(x, np.float64), np.asarray(y, np.float64), np.asarray(z, np.float64)])
    finite = np.isfinite(xyz).all(axis=1)
    values = None if intensity is None else np.asarray(intensity)[finite]
    return np.column_stack([xyz[finite].astype(np.float32), _reflectance(values, int(finite.sum()))])


def _without_empty_fields(raw: bytes) -> bytes:
    """The file with the header's COUNT-0 fields removed (they hold no bytes in the data)."""
    end = raw.find(b"\nDATA ")
    if end < 0:
        return raw
    end = raw.index(b"\n", end + 1) + 1
    lines = raw[:end].decode("ascii", errors="replace").splitlines()
    table = {line.split()[0].upper(): line.split()[1:] for line in lines if line and not line.startswith("#")}
    counts = table.get("COUNT")
    if not counts or "0" not in counts:
        return raw
    keep = [k for k, c in enumerate(counts) if c != "0"]
    out = []
    for line in lines:
        key = line.split()[0].upper() if line.strip() else ""
        if key in ("FIELDS", "SIZE", "TYPE", "COUNT"):
            values = line.split()[1:]
            line = " ".join([line.split()[0], *[values[k] for k in keep]])
        out.append(line)
    return ("\n".join(out) + "\n").encode("ascii") + raw[end:]


def load_pcd(path: Path) -> np.ndarray:
    from pypcd4 import PointCloud

    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise PointFileError(f"cannot read point cloud {path}: {exc.strerror or exc}") from exc
    try:
        cloud = PointCloud.from_fileobj(io.BytesIO(_without_empty_fields(raw)))
        fields = [f for f in cloud.fields]
        missing = [a for a in ("x", "y", "z") if a not in fields]
        if missing:
            raise PointFileError(f"point cloud {path} has no {', '.join(missing)} field (fields: {fields})")
        name = next((n for n in INTENSITY_NAMES if n in fields), None)
        columns = cloud.numpy(("x", "y", "z") + ((name,) if name else ()))
    except PointFileError:
        raise
    except Exception as exc:  # pypcd4 raises its own and pydantic's errors on malformed headers
        raise PointFileError(f"point cloud {path} is not a readable PCD file: {exc}") from None
    return _assemble(columns[:, 0], columns[:, 1], columns[:, 2], columns[:, 3] if name else None)


def load_ply(path: Path) -> np.ndarray:
    from plyfile import PlyData

    try:
        ply = PlyData.read(str(path))
        vertex = ply["vertex"]
    except OSError as exc:
        raise PointFileError(f"cannot read point cloud {path}: {exc.strerror or exc}") from exc
    except Exception as exc:  # plyfile raises PlyParseError, KeyError (no vertex element), ValueError
        raise PointFileError(f"point cloud {path} is not a readable PLY file: {exc}") from None
    names = vertex.data.dtype.names or ()
    missing = [a for a in ("x", "y", "z") if a not in names]
    if missing:
        raise PointFileError(f"point cloud {path} has no {', '.join(missing)} property (properties: {list(names)})")
    name = next((n for n in INTENSITY_NAMES if n in names), None)
    return _assemble(vertex["x"], vertex["y"], vertex["z"], vertex[name] if name else None)


def load_point_file(path: Path) -> np.ndarray:
    """Read a ``.pcd`` or ``.ply`` file; raises :class:`PointFileError`."""
    suffix = Path(path).suffix.lower()
    if suffix == ".pcd":
        return load_pcd(path)
    if suffix == ".ply":
        return load_ply(path)
    raise PointFileError(f"{path}: not a .pcd or .ply file")
