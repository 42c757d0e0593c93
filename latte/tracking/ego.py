"""Ego motion from KITTI raw OXTS packets: poses of the LiDAR in a local world frame.

OXTS ``data/<frame>.txt``: lat, lon (degrees), alt (m), roll, pitch, yaw (rad), then
velocities and accuracies.  Positions use the Mercator projection scaled at the first
packet's latitude (as KITTI's devkit and pykitti do); ``T_world_imu`` is that position with
``Rz(yaw) Ry(pitch) Rx(roll)``; ``T_world_velo = T_world_imu @ T_imu_velo``, with the
IMU-to-LiDAR calibration of ``calib_imu_to_velo.txt``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from latte.geometry import Box3D, wrap_angle

EARTH_RADIUS = 6378137.0  # m


def read_oxts(path: Path) -> np.ndarray:
    """Read one OXTS packet (30 numbers); raise ValueError naming the file."""
    values = np.array([float(v) for v in Path(path).read_text().split()])
    if values.size < 6:
        raise ValueError(f"OXTS file {path} holds {values.size} numbers; a packet has 30")
    return values


def _rotation(roll: float, pitch: float, yaw: float) -> np.ndarray:
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def imu_pose(packet: np.ndarray, scale: float) -> np.ndarray:
    """Return ``T_world_imu`` (4 x 4) of one packet; ``scale`` = cos(first latitude)."""
    lat, lon, alt, roll, pitch, yaw = packet[:6]
    T = np.eye(4)
    T[0, 3] = scale * lon * math.pi * EARTH_RADIUS / 180
    T[1, 3] = scale * EARTH_RADIUS * math.log(math.tan((90 + lat) * math.pi / 360))
    T[2, 3] = alt
    T[:3, :3] = _rotation(roll, pitch, yaw)
    return T


def velo_poses(packets: list[np.ndarray], T_velo_imu: np.ndarray) -> list[np.ndarray]:
    """Return ``T_world_velo`` (4 x 4) for each packet, in one world frame."""
    scale = math.cos(packets[0][0] * math.pi / 180)
    T_imu_velo = np.linalg.inv(T_velo_imu)
    return [imu_pose(p, scale) @ T_imu_velo for p in packets]


def transform_box(box: Box3D, T_to_from: np.ndarray) -> Box3D:
    """Move a box from one LiDAR frame to another by the rigid ``T_to_from`` (4 x 4)."""
    centre = T_to_from[:3, :3] @ np.asarray(box.center) + T_to_from[:3, 3]
    heading = T_to_from[:3, :3] @ np.array([math.cos(box.yaw), math.sin(box.yaw), 0.0])
    return Box3D(tuple(centre), box.size, wrap_angle(math.atan2(heading[1], heading[0])))
