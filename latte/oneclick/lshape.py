"""The L-shape heading of a cluster's footprint: a search over headings, measured against the faces
that look towards the sensor.

The yaw comes from a search over 90 angles in [0, pi/2), as LATTE's, of the L-shape
fit (Zhang et al., 2017), measured against the faces that look towards the sensor: a
LiDAR sees only an object's near side, so the far faces carry no points.
"""

from __future__ import annotations

import math

import numba
import numpy as np


def fit_yaw(
    xy: np.ndarray, steps: int = 90, sensor: tuple[float, float] = (0.0, 0.0), criterion: str = "closeness",
    floor: float = 0.1,
) -> float:
    """Return the footprint orientation in [0, pi/2) of (N, 2) points by an L-shape search over ``steps`` angles.

    At each candidate angle every point is measured against the nearer of the two
    faces turned to the sensor.  ``"variance"`` (LATTE's criterion) picks the
    angle whose two point groups have the least summed variance of that distance;
    ``"closeness"`` (Zhang et al.) the one maximising the sum of inverse distances
    (each at least ``floor``), which holds up better when one face dominates.
    """
    return fit_yaws(xy, steps, sensor, (criterion,), floor)[0]


def fit_yaws(xy: np.ndarray, steps: int, sensor: tuple[float, float], criteria: tuple[str, ...],
             floor: float = 0.1, near: tuple[float, float] | None = None) -> list[float]:
    """:func:`fit_yaw`'s orientation under each of ``criteria``, the distances measured once.
    ``near`` (yaw, within), radians: only the search's angles within ``within`` of ``yaw``
    (modulo pi/2) are tried."""
    for criterion in criteria:
        if criterion not in ("closeness", "variance"):  # "both" is fit_box's choice between them
            raise ValueError(f"criterion must be 'closeness' or 'variance', got {criterion!r}")
    step = np.pi / 2 / steps
    if near is None:
        theta = np.arange(steps) * step
    else:
        centre, reach = round((near[0] % (np.pi / 2)) / step), int(near[1] / step)
        theta = (np.arange(centre - reach, centre + reach + 1) % steps) * step
    close, cost = _yaw_scores(np.ascontiguousarray(xy, dtype=np.float64), theta, float(sensor[0]), float(sensor[1]),
                              float(floor))
    return [float(theta[int(np.argmax(close))]) if criterion == "closeness" else float(theta[int(np.argmin(cost))])
            for criterion in criteria]


@numba.njit(cache=True, nogil=True)
def _yaw_scores(xy, theta, sx, sy, floor):  # pragma: no cover - compiled
    """For each angle of (A,) ``theta``: the closeness score (the sum of inverse distances, each at
    least ``floor``, of the (N, 2) points to the nearer of the two faces turned to the sensor at
    ``(sx, sy)``) and the variance cost (the two point groups' summed variance of that distance)."""
    close = np.zeros(len(theta))
    cost = np.zeros(len(theta))
    for a in range(len(theta)):
        c, s = math.cos(theta[a]), math.sin(theta[a])
        lo1, hi1, lo2, hi2 = np.inf, -np.inf, np.inf, -np.inf
        for i in range(len(xy)):
            u = xy[i, 0] * c + xy[i, 1] * s
            v = xy[i, 1] * c - xy[i, 0] * s
            lo1, hi1, lo2, hi2 = min(lo1, u), max(hi1, u), min(lo2, v), max(hi2, v)
        s1, s2 = sx * c + sy * s, sy * c - sx * s
        f1 = lo1 if abs(lo1 - s1) <= abs(hi1 - s1) else hi1
        f2 = lo2 if abs(lo2 - s2) <= abs(hi2 - s2) else hi2
        n1 = n2 = 0
        m1 = q1 = m2 = q2 = 0.0
        for i in range(len(xy)):
            d1 = abs(xy[i, 0] * c + xy[i, 1] * s - f1)
            d2 = abs(xy[i, 1] * c - xy[i, 0] * s - f2)
            close[a] += 1.0 / max(min(d1, d2), floor)
            if d1 <= d2:
                n1 += 1
                m1 += d1
                q1 += d1 * d1
            else:
                n2 += 1
                m2 += d2
                q2 += d2 * d2
        if n1 > 0:
            cost[a] += q1 / n1 - (m1 / n1) ** 2
        if n2 > 0:
            cost[a] += q2 / n2 - (m2 / n2) ** 2
    return close, cost


def warm_up() -> None:
    """Compile (or load from numba's cache) the heading search on a handful of points."""
    fit_yaws(np.array([[10.0, 0.0], [10.5, 0.2], [11.0, -0.3]]), 90, (0.0, 0.0), ("variance", "closeness"))


def rectangle_area(xy: np.ndarray, theta: float) -> float:
    c, s = math.cos(theta), math.sin(theta)
    return float(np.ptp(xy @ np.array([c, s])) * np.ptp(xy @ np.array([-s, c])))
