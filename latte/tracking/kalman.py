"""A constant-velocity Kalman filter over a box, built from a track's saved boxes.

State (11)::

    x = [cx, cy, cz, yaw, l, w, h, vx, vy, vz, vyaw]
          0   1   2   3   4  5  6   7   8   9   10

Centre and yaw move with their velocities; the size is constant (a car does not
grow).  The measurement is a box: ``z = [cx, cy, cz, yaw, l, w, h]``.  Units are
metres, radians and seconds, in the LiDAR frame of the frame being predicted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from filterpy.kalman import KalmanFilter

from latte.geometry import Box3D, wrap_angle

DIM_X, DIM_Z = 11, 7


@dataclass(frozen=True)
class KalmanConfig:
    """Noise settings (standard deviations)."""

    accel_noise: float = 3.0  # m/s^2: how hard a car may brake or turn between frames
    yaw_accel_noise: float = 1.5  # rad/s^2
    size_noise: float = 0.01  # m per step: sizes barely change
    centre_measurement: float = 0.15  # m: a re-fitted or annotated box's centre
    yaw_measurement: float = 0.05  # rad
    size_measurement: float = 0.1  # m
    initial_velocity: float = 10.0  # m/s: unknown at a track's first box...
    initial_climb: float = 0.5  # m/s: ...but objects on a road barely climb (two boxes a few cm apart in
    #                             height are noise: extrapolated over a second it would lift a car off the road)


@lru_cache(maxsize=64)
def transition(dt: float) -> np.ndarray:
    """Return F (11 x 11, read-only: one per ``dt``): positions and yaw integrate their velocities
    over ``dt`` seconds."""
    F = np.eye(DIM_X)
    for pos, vel in ((0, 7), (1, 8), (2, 9), (3, 10)):
        F[pos, vel] = dt
    F.flags.writeable = False
    return F


@lru_cache(maxsize=64)
def process_noise(dt: float, config: KalmanConfig) -> np.ndarray:
    """Return Q (11 x 11, read-only): white acceleration on centre and yaw, a little drift on size."""
    Q = np.zeros((DIM_X, DIM_X))
    for pos, vel, sigma in ((0, 7, config.accel_noise), (1, 8, config.accel_noise),
                            (2, 9, config.accel_noise / 4), (3, 10, config.yaw_accel_noise)):
        q = sigma**2
        Q[pos, pos] = q * dt**4 / 4
        Q[pos, vel] = Q[vel, pos] = q * dt**3 / 2
        Q[vel, vel] = q * dt**2
    for k in (4, 5, 6):
        Q[k, k] = config.size_noise**2
    Q.flags.writeable = False
    return Q


def box_vector(box: Box3D) -> np.ndarray:
    return np.array([*box.center, box.yaw, *box.size])


def align_yaw(measured: float, reference: float) -> float:
    """Return ``measured`` or ``measured + pi``, whichever is nearer ``reference`` (a box is symmetric)."""
    if abs(wrap_angle(measured - reference)) > math.pi / 2:
        measured = wrap_angle(measured + math.pi)
    return reference + wrap_angle(measured - reference)


class BoxTrack:
    """One track's filter.  Feed it boxes in time order; ask it where the box will be."""

    def __init__(self, box: Box3D, time: float, config: KalmanConfig = KalmanConfig()):
        self.config = config
        kf = KalmanFilter(dim_x=DIM_X, dim_z=DIM_Z)
        kf.H = np.hstack([np.eye(DIM_Z), np.zeros((DIM_Z, DIM_X - DIM_Z))])
        kf.R = np.diag([config.centre_measurement**2] * 3 + [config.yaw_measurement**2]
                       + [config.size_measurement**2] * 3)
        kf.x = np.concatenate([box_vector(box), np.zeros(DIM_X - DIM_Z)])
        kf.P = np.diag([config.centre_measurement**2] * 3 + [config.yaw_measurement**2]
                       + [config.size_measurement**2] * 3 + [config.initial_velocity**2] * 2
                       + [config.initial_climb**2, 1.0])
        self.kf = kf
        self.time = time

    def predict(self, time: float) -> Box3D:
        """Advance the filter to ``time`` (seconds) and return the predicted box."""
        dt = time - self.time
        if dt > 0:
            self.kf.predict(F=transition(dt), Q=process_noise(dt, self.config))
            self.time = time
        return self.box()

    def update(self, box: Box3D) -> Box3D:
        """Correct the filter with a measured box at the current time; return the corrected box."""
        z = box_vector(box)
        z[3] = align_yaw(z[3], float(self.kf.x[3]))
        self.kf.update(z)
        return self.box()

    def face(self, yaw: float) -> None:
        """Turn the state's heading to the direction of ``yaw`` (rad) where it points the other way:
        measurements are aligned to the state's axis, so the direction comes from here (the newest box,
        an annotator's turn)."""
        if abs(wrap_angle(float(self.kf.x[3]) - yaw)) > math.pi / 2:
            self.kf.x[3] = wrap_angle(float(self.kf.x[3]) + math.pi)

    def observe(self, box: Box3D, time: float) -> Box3D:
        self.predict(time)
        return self.update(box)

    def box(self) -> Box3D:
        x = self.kf.x
        size = tuple(float(max(v, 0.05)) for v in x[4:7])
        return Box3D(center=tuple(float(v) for v in x[:3]), size=size, yaw=wrap_angle(float(x[3])))

    @property
    def speed(self) -> float:
        return float(np.hypot(self.kf.x[7], self.kf.x[8]))
